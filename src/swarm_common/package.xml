<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>swarm_common</name>
  <version>0.1.0</version>
  <description>Shared node plumbing of spill-swarm: parameter declaration with ranges, QoS profiles, message conversion, node main.</description>
  <maintainer email="dev@spill-swarm.org">spill-swarm developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>coverage_msgs</exec_depend>
  <exec_depend>swarm_wake</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
