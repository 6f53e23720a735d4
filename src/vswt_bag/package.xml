<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>vswt_bag</name>
  <version>0.1.0</version>
  <description>rosbag2 (Jazzy) bags in MCAP storage, written and read without ROS.</description>
  <maintainer email="vswt@example.org">vswt</maintainer>
  <license>Apache-2.0</license>

  <!-- pip packages (requirements.txt): mcap, mcap-ros2-support (iter_decoded only) -->
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
