<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pcaif_bag</name>
  <version>0.1.0</version>
  <description>rosbag2 recording, replay and inspection for the pcaif graph: a recorder node writing raw messages with their offered QoS into MCAP or sqlite3 bags (through rosbags), and the `pcaif bag` commands play, info, plot, export and from-dataset.</description>
  <maintainer email="pcaif@example.org">pcaif maintainers</maintainer>
  <license>GPL-3.0-only</license>

  <depend>rclpy</depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>visualization_msgs</depend>
  <depend>builtin_interfaces</depend>
  <exec_depend>pcaif_model</exec_depend>
  <exec_depend>pcaif_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- rosbags (rosbag2 reader/writer, pure Python) comes from PyPI: pinned in requirements.txt -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
