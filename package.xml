<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hlwnet_ros</name>
  <version>0.1.0</version>
  <description>
    MS-ATCNN resource and mobility management for hybrid LiFi and WiFi networks
    (Ji and Wu, arXiv 2403.16823): a fast, tested simulation engine with load-balancing
    policies and adaptive update intervals, and a ROS 2 node graph over it.
  </description>
  <maintainer email="hlwnet-ros@example.com">hlwnet_ros maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- ROS 2 runtime: the node graph and the simulated clock -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <!-- the node graph's own interfaces: the sibling ament_cmake package in msg_schemas/ -->
  <exec_depend>hlwnet_msgs</exec_depend>

  <!-- Python keys of the pure core (rosdep names) -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!-- threadpoolctl, cyclonedds (Python), rosbags, mcap and mcap-ros2-support have no rosdep keys:
       they come from requirements.txt (pip). torch only for training (requirements-train.txt). -->

  <test_depend>ament_copyright</test_depend>
  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
