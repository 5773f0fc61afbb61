"""The four nodes' parameter sets (each node package's ``parameters.py``, no ROS import) and the
check ``pcaif graph run`` makes of every parameter it will give them before anything starts: an
unknown node or parameter name is refused naming the closest valid one, a bad value (type, NaN,
range, choices) with the node's own reason (:func:`pcaif_model.parameters.check_value`)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from aif_controller_node.parameters import AIFControllerParameters
from arm_sim_node.parameters import ArmSimParameters
from motor_pcrnn_node.parameters import MotorPCRNNParameters
from pcaif_model.parameters import Spec, check_value, closest, specs
from pcaif_ros.node_parameters import NODE_PARAMETERS_OF_RCLPY
from visual_pcrnn_node.parameters import VisualPCRNNParameters

__all__ = ["NODE_PARAMETERS", "node_specs", "check_node_name", "check_name", "check_parameter"]

# node name -> its parameter dataclass (the order of pcaif_graph.processes.NODES)
NODE_PARAMETERS: dict[str, type] = {
    "visual_pcrnn": VisualPCRNNParameters,
    "motor_pcrnn": MotorPCRNNParameters,
    "aif_controller": AIFControllerParameters,
    "arm_sim": ArmSimParameters,
}


def node_specs(node: str) -> dict[str, Spec]:
    return {s.name: s for s in specs(NODE_PARAMETERS[node])}


def check_node_name(node: str, where: str) -> None:
    if node not in NODE_PARAMETERS:
        raise ValueError(f"{where}: {node!r} is no node of the graph{closest(node, NODE_PARAMETERS)}; the nodes are "
                         f"{', '.join(NODE_PARAMETERS)}")


def check_name(node: str, name: str, where: str) -> None:
    """ValueError naming ``where`` (e.g. '--set alpah_m=1') when ``node`` is no node of the graph,
    ``name`` none of its parameters (the closest valid name given) or a renamed one (its new
    spelling given)."""
    check_node_name(node, where)
    cls = NODE_PARAMETERS[node]
    renamed: Mapping[str, str] = getattr(cls, "renamed", {})
    if name in renamed:
        raise ValueError(f"{where}: {node}.{name} is renamed: {renamed[name]}")
    known = node_specs(node)
    if name not in known and name not in NODE_PARAMETERS_OF_RCLPY:
        raise ValueError(f"{where}: {name!r} is no parameter of {node}{closest(name, known)} (pcaif graph params "
                         f"{node} lists them)")


def check_parameter(node: str, name: str, value: Any, where: str) -> Any:
    """``value`` as the node takes it, or ValueError naming ``where``, the node, the parameter and
    the problem (:func:`check_name`, then type, NaN, range, choices)."""
    check_name(node, name, where)
    if name in NODE_PARAMETERS_OF_RCLPY:
        return value
    try:
        return check_value(node_specs(node)[name], value)
    except ValueError as exc:
        raise ValueError(f"{where}: {node}.{exc}") from None
