<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>sim_world</name>
  <version>0.1.0</version>
  <description>Double-integrator world (eq. 19), metrics, the in-process reference simulator, the world node and mission tools.</description>
  <maintainer email="dev@spill-swarm.org">spill-swarm developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>coverage_msgs</exec_depend>
  <exec_depend>swarm_common</exec_depend>
  <exec_depend>spill_model</exec_depend>
  <exec_depend>uav_agent</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
