<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>vswt_bringup</name>
  <version>0.1.0</version>
  <description>The launcher, the simulation clock (lockstep), the recorder and replay nodes, the run/compare/table1 orchestration and the `vswt` command line.</description>
  <maintainer email="vswt@example.org">vswt</maintainer>
  <license>Apache-2.0</license>

  <!-- the node packages: the launcher starts their nodes -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>vswt_interfaces</exec_depend>
  <exec_depend>vswt_common</exec_depend>
  <exec_depend>vswt_bag</exec_depend>
  <exec_depend>vswt_analysis</exec_depend>
  <exec_depend>vswt_plant</exec_depend>
  <exec_depend>vswt_wind</exec_depend>
  <exec_depend>vswt_controller</exec_depend>
  <exec_depend>vswt_observers</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
