cmake_minimum_required(VERSION 3.8)
project(rins_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

# One line per interface; add new ones here (and document them in the README's Interfaces).
rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Alignment.msg"
  "msg/FlowAck.msg"
  "msg/GimbalState.msg"
  "msg/ImuErrorModel.msg"
  "msg/NavError.msg"
  DEPENDENCIES std_msgs geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
