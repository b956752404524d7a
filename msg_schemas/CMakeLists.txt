cmake_minimum_required(VERSION 3.8)
project(hlwnet_msgs)

if(CMAKE_COMPILER_IS_GNUCXX OR CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  add_compile_options(-Wall -Wextra -Wpedantic)
endif()

find_package(ament_cmake REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(rosidl_default_generators REQUIRED)

# The same files drive the Cyclone DDS fallback of hlwnet_ros at run time (no ROS needed):
# keep this list in step with msg/ and srv/ (test/test_msg_schemas.py checks it).
set(msg_files
  "msg/ApState.msg"
  "msg/ChannelState.msg"
  "msg/HandoverEvent.msg"
  "msg/HostAssignment.msg"
  "msg/Metrics.msg"
  "msg/NetworkSnapshot.msg"
  "msg/Ping.msg"
  "msg/StepDone.msg"
  "msg/StepThroughput.msg"
  "msg/Topology.msg"
  "msg/UeFeedback.msg"
)

set(srv_files
  "srv/AdmitHandover.srv"
  "srv/GetUpdateInterval.srv"
  "srv/ReleaseHandover.srv"
)

rosidl_generate_interfaces(${PROJECT_NAME}
  ${msg_files}
  ${srv_files}
  DEPENDENCIES builtin_interfaces
)

ament_export_dependencies(rosidl_default_runtime)

if(BUILD_TESTING)
  find_package(ament_lint_auto REQUIRED)
  ament_lint_auto_find_test_dependencies()
endif()

ament_package()
