"""The geometry of the arm the live view draws, kept equal to the arm node's: its ``link_lengths``
and ``base`` parameters, or, when its ``body`` is mujoco with a user's ``mjcf`` file, the arm that
file is (:func:`pcaif_model.mujoco_body.mjcf_links`: its joints and pen at qpos = 0; MuJoCo is
loaded then only). They are asked once through the arm node's ``get_parameters`` service when it
appears, and followed on ``/parameter_events`` (the ROS convention for parameter changes:
``link_lengths`` is dynamic on ``arm_sim``, a change of body between episodes). Until the arm
answers, and for an arm node that has no such parameters (another body), the bridge's own
``link_lengths`` and ``base``. A value that does not make an arm (a wrong number of links, a length
≤ 0, a file that cannot be read or drawn) is said and ignored."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

from rcl_interfaces.msg import ParameterEvent, ParameterType
from rcl_interfaces.srv import GetParameters
from rclpy.node import Node
from rclpy.qos import qos_profile_parameter_events

from pcaif_model.arm import Arm, ArmConfig

__all__ = ["GEOMETRY_PARAMETERS", "ArmGeometry", "arm_of"]

GEOMETRY_PARAMETERS = ("link_lengths", "base", "body", "mjcf")


def arm_of(link_lengths: Sequence[float], base: Sequence[float]) -> Arm:
    """The arm drawn (only link lengths and base matter for measured joint angles θ); ValueError
    naming the problem."""
    lengths = tuple(float(v) for v in link_lengths)
    return Arm(ArmConfig(link_lengths=lengths, base=tuple(float(v) for v in base),  # type: ignore[arg-type]
                         joint_offsets=(0.0,) * len(lengths)))


class ArmGeometry:
    """Calls ``on_change(arm)`` whenever the arm node ``arm_node`` (fully qualified) reports link
    lengths or a base other than the ones drawn."""

    def __init__(self, node: Node, arm_node: str, arm: Arm, on_change: Callable[[Arm], None]) -> None:
        self.node, self.arm_node, self.arm, self.on_change = node, arm_node, arm, on_change
        self.log = node.get_logger()
        self.asked = self.answered = False
        self._values: dict[str, Any] = {}  # the arm node's geometry parameters heard so far
        self._client = node.create_client(GetParameters, f"{arm_node}/get_parameters")
        self._sub = node.create_subscription(ParameterEvent, "/parameter_events", self._event,
                                             qos_profile_parameter_events)

    def poll(self) -> None:
        """Ask the arm node for its geometry once its service is there (non-blocking)."""
        if self.asked or not self._client.service_is_ready():
            return
        self.asked = True
        future = self._client.call_async(GetParameters.Request(names=list(GEOMETRY_PARAMETERS)))
        future.add_done_callback(self._answered)

    def wait(self, spin: Callable[[float], None], timeout: float) -> bool:
        """Ask, and spin until the arm answered or ``timeout`` s passed; whether it answered."""
        deadline = time.monotonic() + timeout
        while not self.answered and time.monotonic() < deadline:
            self.poll()
            spin(0.05)
        if not self.answered:
            self.log.info(f"no geometry from {self.arm_node} within {timeout:g} s: drawing the arm of links "
                          f"{list(self.arm.config.link_lengths)} until it gives one")
        return self.answered

    def _answered(self, future: Any) -> None:
        self.answered = True
        response = future.result()
        if response is None:
            return
        values = {name: _value(v) for name, v in zip(GEOMETRY_PARAMETERS, response.values)}
        self._update({k: v for k, v in values.items() if v is not None})

    def _event(self, event: ParameterEvent) -> None:
        if event.node != self.arm_node:
            return
        values = {p.name: _value(p.value) for p in [*event.new_parameters, *event.changed_parameters]
                  if p.name in GEOMETRY_PARAMETERS}
        self._update({k: v for k, v in values.items() if v is not None})

    def _update(self, values: dict[str, Any]) -> None:
        if not values:
            return
        self._values.update(values)
        cfg = self.arm.config
        lengths, base = self._values.get("link_lengths", cfg.link_lengths), self._values.get("base", cfg.base)
        mjcf = self._values.get("mjcf", "") if self._values.get("body") == "mujoco" else ""
        try:
            if mjcf:
                lengths, (x0, y0) = _mjcf_links(mjcf)
                base = [float(base[0]) + x0, float(base[1]) + y0]
            arm = arm_of(lengths, base)
        except ValueError as exc:  # MjcfError too
            self.log.warning(f"{self.arm_node}'s " + (f"mjcf {mjcf}" if mjcf else f"link_lengths {list(lengths)} / base "
                                                     f"{list(base)}") + f": {exc}; still drawing the arm of links "
                             f"{list(cfg.link_lengths)}")
            return
        if (arm.config.link_lengths, arm.config.base) == (cfg.link_lengths, cfg.base):
            return
        self.arm = arm
        self.log.info(f"drawing the arm of {self.arm_node}" + (f" (its MJCF file {mjcf})" if mjcf else "")
                      + f": links {list(arm.config.link_lengths)}, base {list(arm.config.base)}")
        self.on_change(arm)


def _mjcf_links(path: str) -> tuple[tuple[float, ...], tuple[float, float]]:
    """:func:`pcaif_model.mujoco_body.mjcf_links`, imported when an arm has a file: MuJoCo and its
    GL bindings cost 0.4 s of CPU, which a bridge of the kinematic arm never pays."""
    from pcaif_model.mujoco_body import mjcf_links

    return mjcf_links(path)


def _value(value: Any) -> list[float] | str | None:
    """A parameter value's numbers (double or integer array) or string, None for any other type."""
    if value.type == ParameterType.PARAMETER_DOUBLE_ARRAY:
        return [float(v) for v in value.double_array_value]
    if value.type == ParameterType.PARAMETER_INTEGER_ARRAY:
        return [float(v) for v in value.integer_array_value]
    if value.type == ParameterType.PARAMETER_STRING:
        return str(value.string_value)
    return None
