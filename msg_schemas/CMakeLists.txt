cmake_minimum_required(VERSION 3.16)
project(sap_leg_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ActuatorState.msg"
  "msg/ValveCurrents.msg"
  "msg/TorqueCommand.msg"
  "msg/Reference.msg"
  "msg/GroundEstimate.msg"
  "msg/ParameterEstimate.msg"
  "msg/Contact.msg"
  "msg/LegState.msg"
  "msg/BodySupport.msg"
  DEPENDENCIES std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
