<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>spill_model</name>
  <version>0.1.0</version>
  <description>Oil spill spreading (Lehr, eq. 1-2), drift (eq. 3) and elliptical Gaussian thickness (eq. 4, product form); the spill_model node.</description>
  <maintainer email="dev@spill-swarm.org">spill-swarm developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>coverage_msgs</exec_depend>
  <exec_depend>swarm_common</exec_depend>
  <exec_depend>coverage_core</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
