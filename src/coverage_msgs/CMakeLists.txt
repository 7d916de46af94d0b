cmake_minimum_required(VERSION 3.8)
project(coverage_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(nav_msgs REQUIRED)
find_package(rosgraph_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/DensityField.msg"
  "msg/SpillSlick.msg"
  "msg/SpillState.msg"
  "msg/AgentState.msg"
  "msg/AgentStatus.msg"
  "msg/CoverageMetrics.msg"
  "msg/SprayCommand.msg"
  "msg/AuthOdometry.msg"
  "msg/AuthAccelStamped.msg"
  "msg/AuthTwistStamped.msg"
  "msg/AuthClock.msg"
  "msg/SprayDeposits.msg"
  "msg/RadioLinks.msg"
  "msg/AgentHello.msg"
  "msg/OilObservation.msg"
  "msg/OilForecast.msg"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs nav_msgs rosgraph_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
