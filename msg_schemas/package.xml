<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hlwnet_msgs</name>
  <version>0.1.0</version>
  <description>
    ROS 2 interfaces of the hlwnet_ros node graph (MS-ATCNN load balancing and adaptive
    update intervals in hybrid LiFi/WiFi networks): per-UE channel state, the per-step
    network snapshot, UE feedback, AP state and allocation, handover signalling with
    per-leg stamps, step completion and metrics.
  </description>
  <maintainer email="hlwnet-ros@example.com">hlwnet_ros maintainers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>builtin_interfaces</depend>
  <depend>service_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <test_depend>ament_lint_auto</test_depend>
  <test_depend>ament_lint_common</test_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
