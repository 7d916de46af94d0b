<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>swarm_wake</name>
  <version>0.1.0</version>
  <description>Wake-ups that cost what is ready: a queue the middleware fills with the subscriptions and services that have new data (rcl's on-new-message / on-new-request callbacks), so the lean executor waits on one condition instead of rebuilding a wait set over every entity.</description>
  <maintainer email="dev@spill-swarm.org">spill-swarm developers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>ament_cmake_python</buildtool_depend>

  <depend>rcl</depend>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
