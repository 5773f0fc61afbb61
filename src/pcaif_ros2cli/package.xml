<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pcaif_ros2cli</name>
  <version>0.1.0</version>
  <description>A stand-in for the ros2 command line (the PyPI ROS 2 wheels have none), every verb in one package: run, topic, node, interface, param, action, launch, pkg, bag. scripts/ros2 is its entry.</description>
  <maintainer email="pcaif@example.org">pcaif maintainers</maintainer>
  <license>GPL-3.0-only</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>action_msgs</exec_depend>
  <exec_depend>pcaif_interfaces</exec_depend>
  <exec_depend>pcaif_model</exec_depend>
  <exec_depend>pcaif_ros</exec_depend>
  <exec_depend>pcaif_bag</exec_depend>
  <exec_depend>pcaif_graph</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
