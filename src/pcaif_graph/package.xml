<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pcaif_graph</name>
  <version>0.1.0</version>
  <description>The graph runner of the PC-RNN active-inference graph: the `pcaif graph` commands (launcher of the four nodes and the recorder, the runner's client node, experiments through the graph and from their bags), the episode server of the write action.</description>
  <maintainer email="pcaif@example.org">pcaif maintainers</maintainer>
  <license>GPL-3.0-only</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>action_msgs</exec_depend>
  <exec_depend>pcaif_interfaces</exec_depend>
  <exec_depend>pcaif_model</exec_depend>
  <exec_depend>pcaif_apps</exec_depend>
  <exec_depend>pcaif_ros</exec_depend>
  <exec_depend>pcaif_bag</exec_depend>
  <exec_depend>pcaif_viz</exec_depend>
  <exec_depend>visual_pcrnn_node</exec_depend>
  <exec_depend>motor_pcrnn_node</exec_depend>
  <exec_depend>aif_controller_node</exec_depend>
  <exec_depend>arm_sim_node</exec_depend>
  <exec_depend>ros2launch</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
