<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>vswt_plant</name>
  <version>0.1.0</version>
  <description>The 8-state nonlinear 5 MW variable-speed wind turbine (eqs 1-19, 22) as a ROS 2 node: publishes the measured rotor speed and, on a separate evaluation topic, the ground truth.</description>
  <maintainer email="vswt@example.org">vswt</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>vswt_interfaces</exec_depend>
  <exec_depend>vswt_common</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
