cmake_minimum_required(VERSION 3.16)
project(headchair_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/HeadAngles.msg"
  "msg/EyeState.msg"
  "msg/FaceFeatures.msg"
  "msg/ChairState.msg"
  "msg/ControlStatus.msg"
  "msg/VisionCalibration.msg"
  DEPENDENCIES std_msgs builtin_interfaces
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
