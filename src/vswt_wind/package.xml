<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>vswt_wind</name>
  <version>0.1.0</version>
  <description>Wind node of vswt: constant, step, ramp, sinusoid (the paper's profiles), IEC 61400-1 turbulence (Kaimal) and extreme operating gust, CSV, OpenFAST .hh and TurbSim .bts hub-height wind speed.</description>
  <maintainer email="vswt@example.org">vswt</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>vswt_interfaces</exec_depend>
  <exec_depend>vswt_common</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
