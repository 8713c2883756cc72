# ROS 2 Jazzy's tf2_msgs (ros2/geometry2, branch jazzy), its TFMessage only (the graph's /tf): the upstream
# file unchanged, so that its type hash is the upstream one. Built by scripts/build_interfaces.sh.
cmake_minimum_required(VERSION 3.16)
project(tf2_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TFMessage.msg"
  DEPENDENCIES builtin_interfaces geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
