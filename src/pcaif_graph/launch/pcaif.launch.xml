<?xml version="1.0"?>
<!-- The four nodes of the graph, as `pcaif graph run` starts them (pcaif_graph/processes.py, NODES):
     same packages, executables, node names and namespace, each with its package's params file; and
     the episode server of the write action (ros2 action send_goal /pcaif/write
     pcaif_interfaces/action/WriteLetter "{letter: a}", with -f for the feedback).
     Here: scripts/ros2 launch pcaif_graph pcaif.launch.xml [letters:=abc] (the same arguments).
     On a full ROS 2 install: ros2 launch pcaif_graph pcaif.launch.xml [namespace:=/pcaif]
     [letters:=all] [visual_model:=FILE.npz] [motor_model:=FILE.npz]. Unlike `pcaif graph run`, it starts no
     runner client: episodes are driven by whatever publishes episode/start
     (the arm announces each on episode/begin). -->
<launch>
  <arg name="namespace" default="/pcaif" description="namespace of the nodes and topics (pcaif graph run --namespace)"/>
  <arg name="letters" default="" description="letters the RNN nodes must know (abc, all, ...); with empty models: the shipped a, b, c models if all among a, b, c, else the 20-letter ones (pcaif graph run --letters)"/>
  <arg name="visual_model" default="" description="visual model (.npz); empty: the shipped one that knows `letters` (pcaif graph run --visual)"/>
  <arg name="motor_model" default="" description="motor model (.npz); empty: the shipped one that knows `letters` (pcaif graph run --motor)"/>

  <node pkg="visual_pcrnn_node" exec="visual_pcrnn_node" name="visual_pcrnn" namespace="$(var namespace)" output="screen">
    <param from="$(find-pkg-share visual_pcrnn_node)/config/visual_pcrnn.yaml"/>
    <param name="model" value="$(var visual_model)"/>
    <param name="letters" value="$(var letters)"/>
  </node>
  <node pkg="motor_pcrnn_node" exec="motor_pcrnn_node" name="motor_pcrnn" namespace="$(var namespace)" output="screen">
    <param from="$(find-pkg-share motor_pcrnn_node)/config/motor_pcrnn.yaml"/>
    <param name="model" value="$(var motor_model)"/>
    <param name="letters" value="$(var letters)"/>
  </node>
  <node pkg="aif_controller_node" exec="aif_controller_node" name="aif_controller" namespace="$(var namespace)" output="screen">
    <param from="$(find-pkg-share aif_controller_node)/config/aif_controller.yaml"/>
  </node>
  <node pkg="arm_sim_node" exec="arm_sim_node" name="arm_sim" namespace="$(var namespace)" output="screen">
    <param from="$(find-pkg-share arm_sim_node)/config/arm_sim.yaml"/>
  </node>
  <node pkg="pcaif_graph" exec="episode_server" name="episode_server" namespace="$(var namespace)" output="screen">
    <param name="letters" value="$(var letters)"/>
  </node>
</launch>
