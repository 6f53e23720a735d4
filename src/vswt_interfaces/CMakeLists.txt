cmake_minimum_required(VERSION 3.8)
project(vswt_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Wind.msg"
  "msg/RotorSpeed.msg"
  "msg/Command.msg"
  "msg/PlantState.msg"
  "msg/StepAck.msg"
  "msg/StateEstimate.msg"
  "msg/DisturbanceEstimate.msg"
  "msg/StepTiming.msg"
  DEPENDENCIES std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
