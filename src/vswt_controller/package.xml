<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>vswt_controller</name>
  <version>0.1.0</version>
  <description>Controllers of vswt, one node each on the same topics: SWTC (eq. 84), SMC, QSMC, PI, QFT and NREL ROSCO.</description>
  <maintainer email="vswt@example.org">vswt</maintainer>
  <license>Apache-2.0</license>

  <!-- pip packages (requirements.txt): rosco (ROSCO tuning and its DISCON library) -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>vswt_interfaces</exec_depend>
  <exec_depend>vswt_common</exec_depend>
  <exec_depend>vswt_plant</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-sympy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
