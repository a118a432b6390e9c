<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>symtrack_ros</name>
  <version>0.1.0</version>
  <description>Launch wrapper for the symtrack wayside monitoring node (the Rust binary `symtrack`, built with cargo).</description>
  <maintainer email="symtrack@example.org">symtrack</maintainer>
  <license>MIT OR Apache-2.0</license>
  <buildtool_depend>ament_cmake</buildtool_depend>
  <exec_depend>symtrack_msgs</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
