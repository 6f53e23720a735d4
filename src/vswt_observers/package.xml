<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>vswt_observers</name>
  <version>0.1.0</version>
  <description>Observers of vswt: sliding mode observer (eqs 25-39) and nonlinear friction and disturbance observer (eqs 41-52).</description>
  <maintainer email="vswt@example.org">vswt</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>vswt_interfaces</exec_depend>
  <exec_depend>vswt_common</exec_depend>
  <exec_depend>vswt_plant</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
