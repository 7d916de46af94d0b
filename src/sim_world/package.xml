<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>sim_world</name>
  <version>0.4.0</version>
  <description>the world: double integrators of eq. 19, dispersant deposition, coverage metrics, the world node (owner of /clock)</description>
  <maintainer email="dev@spill-swarm.org">spill-swarm developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>coverage_msgs</exec_depend>
  <exec_depend>swarm_common</exec_depend>
  <exec_depend>coverage_core</exec_depend>
  <exec_depend>swarm_wake</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
