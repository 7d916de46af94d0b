<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>uav_agent</name>
  <version>0.1.0</version>
  <description>Voronoi cells, centroids (eq. 6-7), centroid filter (eq. 17) and sliding-mode control (eq. 10-11, 18); the per-UAV agent node.</description>
  <maintainer email="dev@spill-swarm.org">spill-swarm developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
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
