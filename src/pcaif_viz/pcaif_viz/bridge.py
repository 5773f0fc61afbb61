"""The live view's bridge node: every topic of the graph served over the Foxglove WebSocket
protocol, as ``foxglove_bridge`` serves it, so the Foxglove app plots the graph while it runs.

Run it beside any running graph, or let ``pcaif graph run --foxglove [PORT]`` start it::

    ros2 run pcaif_viz bridge --ros-args -p namespace:=/pcaif -p port:=8765 [-p host:=0.0.0.0]
    pcaif viz [--namespace /pcaif] [--port 8765] [--host 127.0.0.1]

Each topic is one channel: its messages in their ROS 2 CDR encoding (the serialized bytes the
subscription received, unchanged: ``encoding`` ``cdr``), its type as the schema name and the
``ros2msg`` schema of :mod:`pcaif_viz.schemas`. The topics are the graph's topic table
(:mod:`pcaif_ros.topics`, under ``namespace``: advertised from the start, with their table types)
and whatever else is published under ``namespace`` (discovered every ``discovery_period`` s, with
the publishers' type). Messages are stamped with the time they arrived (ns, system clock), as
foxglove_bridge does; the header stamps are in the messages.

The server is the Foxglove SDK's (``foxglove-sdk``): it speaks the ``foxglove.sdk.v1`` subprotocol,
binds ``host`` (127.0.0.1 unless asked), and sends each client only the channels it subscribed
to. A client that does not keep up does not hold the graph back: each client has a queue of
``backlog`` messages (the SDK's message_backlog_size); when it is full the oldest message is dropped
for that client alone; a client whose control messages (advertisements, status) back up as far
is disconnected. Logging into a channel never waits for a client, and the ROS subscriptions keep
their history (reliable, keep-last ``qos_depth``) whatever the clients do.

The arm itself: two more channels, the SDK's typed ones (protobuf), from every ``joint_states``
message by forward kinematics of the arm of ``link_lengths`` and ``base``
(:mod:`pcaif_viz.arm_scene`): ``arm/scene`` (``foxglove.SceneUpdate``: the links, the joints, the
pen and the pen's trace of the episode) and ``arm/transforms`` (``foxglove.FrameTransforms``: a
frame per joint and the pen's). A joint state it cannot draw (a joint missing, not finite) is
counted and said once; the bridge goes on.

Exit codes: 0 stopped by SIGINT / SIGTERM; 2 a bad parameter or the port cannot be bound (the
message says which and why); 1 anything else.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Callable
from typing import Any

import foxglove
from foxglove.channels import FrameTransformsChannel, SceneUpdateChannel
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from pcaif_model.joint_map import default_joint_names
from pcaif_ros import topics
from pcaif_ros.convert import stamp_ns
from pcaif_ros.process import STOP_PARENT, RosProcess
from pcaif_ros.qos import EVENT_QOS, STEP_QOS
from pcaif_viz.arm_geometry import ArmGeometry
from pcaif_viz.arm_scene import (
    SCENE_TOPIC,
    TRANSFORMS_TOPIC,
    ArmScene,
    frame_transforms,
    scene_update,
)
from pcaif_viz.bridge_settings import BridgeError, BridgeSettings, declare_settings
from pcaif_viz.defaults import DEFAULT_HOST, DEFAULT_PORT
from pcaif_viz.schemas import SchemaError, msg_class, ros2msg_schema

__all__ = ["BridgeError", "BridgeSettings", "FoxgloveBridge", "main", "DEFAULT_PORT", "DEFAULT_HOST"]

SUBPROTOCOL = "foxglove.sdk.v1"


class FoxgloveBridge:
    """Raw ROS subscriptions of one node feeding Foxglove channels of one SDK context; the
    WebSocket server on that context."""

    def __init__(self, node: Node, settings: BridgeSettings, spin: Callable[[float], None] | None = None) -> None:
        """``spin``: to wait (up to ``arm_wait`` s) for the arm's geometry before subscribing."""
        self.node = node
        self.settings = settings
        self.log = node.get_logger()
        self.context = foxglove.Context()
        self.channels: dict[str, foxglove.Channel] = {}
        self.types: dict[str, str] = {}
        self.skipped: dict[str, str] = {}
        self.forwarded = 0
        self._subs: list[Any] = []
        try:
            self.server = foxglove.start_server(
                name=f"pcaif {settings.namespace}", host=settings.host, port=int(settings.port),
                context=self.context, supported_encodings=["cdr"], message_backlog_size=int(settings.backlog))
        except RuntimeError as exc:  # the SDK's FoxgloveError: e.g. "Failed to bind port: Address already in use"
            raise BridgeError(f"cannot serve on {settings.host}:{settings.port}: {exc}") from None
        self.scene = ArmScene(settings.arm, default_joint_names(len(settings.link_lengths)))
        self.scene_channel = SceneUpdateChannel(topics.resolve(SCENE_TOPIC, settings.namespace), context=self.context)
        self.tf_channel = FrameTransformsChannel(topics.resolve(TRANSFORMS_TOPIC, settings.namespace),
                                                 context=self.context)
        self.undrawn = 0
        self.geometry = ArmGeometry(node, settings.arm_node_name, settings.arm,
                                    lambda arm: self.scene.set_arm(arm, default_joint_names(arm.n_joints)))
        if spin is not None:  # before subscribing: a runner that waits for the bridge's readers waits for this too
            self.geometry.wait(spin, float(settings.arm_wait))
        for name, type_ in topics.graph_topics(settings.namespace, include_teacher=True):
            self._bridge(name, type_)
        for action in topics.ACTIONS:  # an action's feedback (its _action topics are hidden to discover())
            self._bridge(topics.resolve(action.feedback_topic, settings.namespace), action.feedback_type)
        ns = settings.namespace
        self._subs.append(node.create_subscription(JointState, topics.resolve(topics.topic("joint_states").name, ns),
                                                   self._draw_arm, STEP_QOS))
        self._subs.append(node.create_subscription(String, topics.resolve(topics.topic("begin").name, ns),
                                                   self._episode_begins, EVENT_QOS))

    @property
    def url(self) -> str:
        return f"ws://{self.settings.host}:{self.server.port}"

    def discover(self) -> None:
        """Bridge the topics published under the namespace that are not bridged yet (and ask the
        arm node for its geometry once it is there)."""
        self.geometry.poll()
        for name, types in self.node.get_topic_names_and_types():
            if name in self.channels or name in self.skipped or not name.startswith(self.settings.prefix):
                continue
            if any(part.startswith("_") for part in name.split("/")) or not self.node.get_publishers_info_by_topic(name):
                continue  # hidden, or known only from subscriptions
            if len(types) > 1:
                self.log.warning(f"topic {name} has several types {types}: serving {types[0]}")
            self._bridge(name, types[0])

    def _bridge(self, name: str, type_: str) -> None:
        try:
            schema = ros2msg_schema(type_)
            cls = msg_class(type_)
        except SchemaError as exc:
            self.skipped[name] = str(exc)
            self.log.warning(f"not serving {name} [{type_}]: {exc}")
            return
        channel = foxglove.Channel(name, message_encoding="cdr", context=self.context,
                                   schema=foxglove.Schema(name=type_, encoding="ros2msg", data=schema.encode()))
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=int(self.settings.qos_depth),
                         reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
        infos = self.node.get_publishers_info_by_topic(name)
        if infos and not all(int(i.qos_profile.reliability) == int(ReliabilityPolicy.RELIABLE) for i in infos):
            qos.reliability = ReliabilityPolicy.BEST_EFFORT  # a reliable reader would not match them
        self._subs.append(self.node.create_subscription(cls, name, self._forwarder(channel), qos, raw=True))
        self.channels[name] = channel
        self.types[name] = type_

    def _forwarder(self, channel: foxglove.Channel) -> Callable[..., None]:
        # rclpy calls a raw subscription's callback with (bytes, MessageInfo) when it takes two arguments
        log = channel.log

        def on_message(data: bytes, info: Any) -> None:
            log(data, log_time=int(info["received_timestamp"]))
            self.forwarded += 1

        return on_message

    def _draw_arm(self, msg: JointState) -> None:
        try:
            posture = self.scene.update(list(msg.name), list(msg.position), stamp_ns(msg.header.stamp))
        except ValueError as exc:
            self.undrawn += 1
            if self.undrawn == 1:
                self.log.warning(f"cannot draw the arm from joint_states (counting, not saying again): {exc}")
            return
        now = time.time_ns()
        self.scene_channel.log(scene_update(posture, topics.FRAME_ID), log_time=now)
        self.tf_channel.log(frame_transforms(posture, self.scene.arm, self.scene.joint_names, topics.FRAME_ID),
                            log_time=now)

    def _episode_begins(self, msg: String) -> None:
        try:
            self.scene.begin(int(json.loads(msg.data)["stamp0_ns"]))
        except (ValueError, KeyError, TypeError) as exc:
            self.log.warning(f"episode/begin without a stamp0_ns ({exc!r}): the pen trace goes on")

    def close(self) -> None:
        self.server.stop()


def run(args: list[str] | None = None, settings: BridgeSettings | None = None) -> int:
    """The bridge until SIGINT / SIGTERM (``settings``: instead of the node's parameters)."""
    proc = RosProcess(args)
    node = proc.node("pcaif_viz")
    log = node.get_logger()
    bridge: FoxgloveBridge | None = None
    code = 0
    try:
        bridge = FoxgloveBridge(node, settings or declare_settings(node), proc.spin_once)
        log.info(f"serving {len(bridge.channels)} topics of {bridge.settings.namespace} on {bridge.url} "
                 f"(Foxglove: Open connection → Foxglove WebSocket → {bridge.url})")
        next_discovery = 0.0
        while not (why := proc.stopping):
            now = time.monotonic()
            if now >= next_discovery:
                bridge.discover()
                next_discovery = now + float(bridge.settings.discovery_period)
            proc.spin_once(0.05)
        if why == STOP_PARENT:
            log.warning("the graph runner that started this bridge is gone: stopping")
        log.info(f"stopping: {bridge.forwarded} messages forwarded, {bridge.undrawn} joint states not drawn")
    except BridgeError as exc:
        log.error(str(exc))
        code = 2
    except Exception as exc:  # a message the live view cannot convert is counted, never stops the bridge  # noqa: BLE001
        log.error(f"bridge failed: {type(exc).__name__}: {exc}")
        code = 1
    finally:
        if bridge is not None:
            bridge.close()
        proc.close()
    return code


def main(args: list[str] | None = None) -> int:
    return run(sys.argv if args is None else args)


if __name__ == "__main__":
    sys.exit(main())
