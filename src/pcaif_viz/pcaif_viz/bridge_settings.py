"""The bridge node's parameters (:mod:`pcaif_viz.bridge`): a frozen dataclass, checked when made
(BridgeError naming the parameter), and their declaration on the node, with descriptions."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node

from pcaif_model.arm import Arm, ArmConfig
from pcaif_ros import topics
from pcaif_viz.arm_geometry import arm_of
from pcaif_viz.defaults import DEFAULT_HOST, DEFAULT_PORT

__all__ = ["BridgeError", "BridgeSettings", "declare_settings"]


class BridgeError(RuntimeError):
    """The bridge cannot start: a bad parameter, or the port cannot be bound."""


@dataclass(frozen=True)
class BridgeSettings:
    """The bridge node's parameters."""

    namespace: str = topics.DEFAULT_NAMESPACE
    host: str = DEFAULT_HOST
    port: int = DEFAULT_PORT
    discovery_period: float = 0.5
    qos_depth: int = 1000
    backlog: int = 1024
    link_lengths: tuple[float, ...] = ArmConfig().link_lengths
    base: tuple[float, float] = ArmConfig().base
    arm_node: str = "arm_sim"
    arm_wait: float = 2.0

    def __post_init__(self) -> None:
        if not self.namespace.startswith("/"):
            raise BridgeError(f"namespace must be absolute (start with '/'), got {self.namespace!r}")
        if not (0 <= int(self.port) <= 65535):
            raise BridgeError(f"port must be in [0, 65535] (0: any free port), got {self.port}")
        if not self.host:
            raise BridgeError("host must not be empty (127.0.0.1: this machine only; 0.0.0.0: every interface)")
        if not (0.01 <= float(self.discovery_period) <= 60.0):
            raise BridgeError(f"discovery_period must be in [0.01, 60] s, got {self.discovery_period}")
        if int(self.qos_depth) < 1 or int(self.backlog) < 1:
            raise BridgeError(f"qos_depth and backlog must be ≥ 1, got {self.qos_depth} and {self.backlog}")
        try:
            self.arm  # noqa: B018  (checks the geometry: ValueError naming the problem)
        except ValueError as exc:
            raise BridgeError(f"link_lengths / base: {exc}") from None
        if not self.arm_node or not (0.0 <= float(self.arm_wait) <= 60.0):
            raise BridgeError(f"arm_node must not be empty and arm_wait in [0, 60] s, got {self.arm_node!r}, "
                              f"{self.arm_wait}")

    @property
    def arm(self) -> Arm:
        """The arm drawn until the arm node says otherwise (:mod:`pcaif_viz.arm_geometry`)."""
        return arm_of(self.link_lengths, self.base)

    @property
    def arm_node_name(self) -> str:
        """The arm node's fully qualified name (``arm_node`` resolved under the namespace)."""
        return self.arm_node if self.arm_node.startswith("/") else self.prefix + self.arm_node

    @property
    def prefix(self) -> str:
        return "/" + self.namespace.strip("/") + "/" if self.namespace.strip("/") else "/"


def declare_settings(node: Node) -> BridgeSettings:
    """Declare the node's parameters and check them (BridgeError with the reason)."""
    d = BridgeSettings.__dataclass_fields__

    def declare(name: str, desc: str) -> Any:
        return node.declare_parameter(name, d[name].default, ParameterDescriptor(description=desc, read_only=True)).value

    return BridgeSettings(
        namespace=declare("namespace", "the graph's namespace: its topic table resolved under it, and every topic "
                                       "published below it"),
        host=declare("host", "address the WebSocket server binds (127.0.0.1: this machine only)"),
        port=declare("port", "TCP port of the WebSocket server (0: any free port)"),
        discovery_period=declare("discovery_period", "seconds between discoveries of new topics"),
        qos_depth=declare("qos_depth", "history depth of the ROS subscriptions (reliable, keep-last)"),
        backlog=declare("backlog", "messages queued per WebSocket client before its oldest is dropped"),
        link_lengths=tuple(declare("link_lengths", "the drawn arm's link lengths (canvas units), as the arm's")),
        base=tuple(declare("base", "the drawn arm's base (x, y) in frame canvas, as the arm's")),
        arm_node=declare("arm_node", "the arm node whose link_lengths and base the drawn arm follows (relative: "
                                     "under the namespace)"),
        arm_wait=declare("arm_wait", "seconds to wait at start for the arm node's geometry before subscribing"),
    )
