<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>vswt_analysis</name>
  <version>0.1.0</version>
  <description>Everything computed from the bags, without ROS: series, metrics, loads, report, Tables 1 and 2, scenario sets, plots and the in-process study harness.</description>
  <maintainer email="vswt@example.org">vswt</maintainer>
  <license>Apache-2.0</license>

  <!-- pip packages (requirements.txt): rainflow; no rclpy: nothing here imports it -->
  <exec_depend>vswt_bag</exec_depend>
  <exec_depend>vswt_common</exec_depend>
  <exec_depend>vswt_plant</exec_depend>
  <exec_depend>vswt_controller</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
