<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pcaif_viz</name>
  <version>0.1.0</version>
  <description>Live view of the pcaif graph: the bridge node serving every graph topic over the Foxglove WebSocket protocol (CDR messages, ros2msg schemas, as foxglove_bridge does), `pcaif viz`, and the Foxglove layout.</description>
  <maintainer email="pcaif@example.org">pcaif maintainers</maintainer>
  <license>GPL-3.0-only</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rosidl_adapter</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>pcaif_model</exec_depend>
  <exec_depend>pcaif_ros</exec_depend>
  <!-- foxglove-sdk (the Foxglove WebSocket server) comes from PyPI: pinned in requirements.txt -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
