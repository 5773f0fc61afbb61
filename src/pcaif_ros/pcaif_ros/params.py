"""Parameter declaration from a node's parameter dataclass (:mod:`pcaif_model.parameters`: each
field's default, range and description), with validation.

:meth:`Params.read` declares every field of the dataclass with its descriptor (description,
range or choices, read-only unless ``dynamic``) and returns the dataclass filled with the values
the node got. Every value is checked at start-up (:func:`pcaif_model.parameters.check_value`: type,
NaN, range, choices, length, the same check ``pcaif graph run`` makes before it starts anything):
a bad one is collected with its reason (and its default used), and :meth:`Params.check` raises
:class:`StartupError` naming every bad parameter; the node then logs it and exits with status 2.
:meth:`Params.check` also looks at the overrides the node was given (``-p``, ``--params-file``): a
renamed parameter (the dataclass's ``renamed``) is refused with its new spelling; a name the node
does not declare is logged as a warning naming the closest one it does.

Most parameters are read-only after start-up (restart the node to change them). Those declared
``dynamic=True`` (the gains, the perturbation, the model files: what an experiment sweeps) can be
set while the node runs (``ros2 param set``, or a SetParameters service call) *between* episodes:
the node validates the new values as at start-up and refuses a change while an episode runs
(:meth:`GraphNode.allow_dynamic`); a change of several parameters of one node is applied at once,
all or nothing.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import TYPE_CHECKING, Any, TypeVar

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
)
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterException,
)

from pcaif_model.parameters import Spec, check_value, closest, specs

if TYPE_CHECKING:
    from rclpy.node import Node

__all__ = ["StartupError", "Params", "descriptor", "unknown_parameter"]

T = TypeVar("T")

_TYPES = {"double": ParameterType.PARAMETER_DOUBLE, "integer": ParameterType.PARAMETER_INTEGER,
          "bool": ParameterType.PARAMETER_BOOL, "string": ParameterType.PARAMETER_STRING,
          "double_array": ParameterType.PARAMETER_DOUBLE_ARRAY}


class StartupError(RuntimeError):
    """The node cannot start (bad parameter, unreadable model); the message says why."""


def descriptor(spec: Spec) -> ParameterDescriptor:
    """The ROS descriptor of a parameter: type, description, range or choices, read-only unless
    dynamic. Doubles are dynamically typed so that an integer (``-p rate:=300``) is accepted as
    the same double."""
    r = spec.range
    d = ParameterDescriptor(name=spec.name, type=_TYPES[spec.kind], description=spec.description,
                            additional_constraints=spec.constraint(), read_only=not spec.dynamic)
    if spec.kind == "double" and r.lo is not None and r.hi is not None:
        d.floating_point_range = [FloatingPointRange(from_value=float(r.lo), to_value=float(r.hi), step=0.0)]
        d.dynamic_typing = True
    elif spec.kind == "integer" and r.lo is not None and r.hi is not None:
        d.integer_range = [IntegerRange(from_value=int(r.lo), to_value=int(r.hi), step=1)]
    return d


def unknown_parameter(node: str, name: str, names: Iterable[str]) -> str:
    """The reason a name is no parameter of ``node``, naming the closest one."""
    return f"{name}: no such parameter of {node}{closest(name, names)}"


class Params:
    def __init__(self, node: Node) -> None:
        self.node = node
        self.errors: list[str] = []
        self.specs: dict[str, Spec] = {}
        self.values: dict[str, Any] = {}
        self.renamed: dict[str, str] = {}
        self._overrides_checked = False

    @property
    def dynamic(self) -> set[str]:
        """Names of the parameters that may be set at run time."""
        return {n for n, s in self.specs.items() if s.dynamic}

    def read(self, cls: type[T]) -> T:
        """Declare every parameter of the dataclass ``cls`` (those already declared are kept) and
        return it filled with the node's values (a bad value: its default, the reason collected)."""
        self.renamed.update(getattr(cls, "renamed", {}))
        out = {}
        for spec in specs(cls):
            if spec.name not in self.specs:
                self.specs[spec.name] = spec
                self.values[spec.name] = self._declare(spec)
            value = self.values[spec.name]
            out[spec.name] = tuple(value) if spec.kind == "double_array" else value
        return cls(**out)

    def _declare(self, spec: Spec) -> Any:
        try:
            value = self.node.declare_parameter(spec.name, spec.default, descriptor(spec)).value
        except InvalidParameterValueException as exc:
            self.errors.append(f"{spec.name}: {exc}")
            return spec.default
        except InvalidParameterTypeException as exc:
            self.errors.append(f"{spec.name}: wrong type ({exc})")
            return spec.default
        except ParameterException as exc:
            self.errors.append(f"{spec.name}: {exc}")
            return spec.default
        try:
            return check_value(spec, value)
        except ValueError as exc:
            self.errors.append(str(exc))
            return spec.default

    def is_double(self, name: str) -> bool:
        return name in self.specs and self.specs[name].kind == "double"

    def runtime_value(self, name: str, value: Any) -> Any:
        """A run-time value of a dynamic parameter, checked as at start-up (type, range, choices,
        length); raises ValueError naming the parameter. rclpy checks the descriptor's range too;
        this also covers open ranges, NaN and choices, and turns integers of double parameters
        into floats."""
        return check_value(self.specs[name], value) if name in self.specs else value

    def fail(self, name: str, reason: str) -> None:
        self.errors.append(f"{name}: {reason}")

    def check_overrides(self) -> None:
        """Refuse renamed parameters among the node's overrides (collected as errors); warn about
        overrides the node does not declare, naming the closest parameter it does. rclpy keeps
        the overrides of ``-p`` and ``--params-file`` in ``Node._parameter_overrides`` (no public
        accessor in Jazzy); a node without it is not checked."""
        if self._overrides_checked:
            return
        self._overrides_checked = True
        given = getattr(self.node, "_parameter_overrides", {})
        for name in sorted(given):
            if name in self.renamed:
                self.errors.append(f"{name}: renamed: {self.renamed[name]}")
            elif name not in self.specs and not self.node.has_parameter(name):
                self.node.get_logger().warning(
                    f"parameter override {name} ignored: {unknown_parameter(self.node.get_name(), name, self.specs)}")

    def check(self) -> None:
        self.check_overrides()
        if self.errors:
            raise StartupError("bad parameters: " + "; ".join(self.errors))
