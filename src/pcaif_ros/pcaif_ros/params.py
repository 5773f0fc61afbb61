"""Parameter declaration with descriptors (description, range, read-only) and validation.

Every value is checked at start-up: a wrong type, a value outside its range or a value a core
class refuses is collected with its reason, and :meth:`Params.check` raises :class:`StartupError`
naming every bad parameter; the node then logs it and exits with status 2.

Most parameters are read-only after start-up (restart the node to change them). Those declared
``dynamic=True`` (the gains, the perturbation, the model files: what an experiment sweeps) can be
set while the node runs (``ros2 param set``, or a SetParameters service call) *between* episodes:
the node validates the new values as at start-up and refuses a change while an episode runs
(:meth:`GraphNode.allow_dynamic`); a change of several parameters of one node is applied at once,
all or nothing.
"""

from __future__ import annotations

import builtins
from typing import TYPE_CHECKING, Any, Optional, Sequence, cast

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterException,
)

if TYPE_CHECKING:
    from rclpy.node import Node

__all__ = ["StartupError", "Params"]


class StartupError(RuntimeError):
    """The node cannot start (bad parameter, unreadable model); the message says why."""


class Params:
    def __init__(self, node: Node) -> None:
        self.node = node
        self.errors: list[str] = []
        self.dynamic: set[str] = set()  # names of the parameters that may be set at run time
        self._bounds: dict[str, tuple[Any, ...]] = {}  # float parameters: (lo, hi, open_low)
        self._choices: dict[str, tuple[Any, ...]] = {}  # string parameters with a fixed set of values

    def _declare(self, name: str, default: Any, desc: ParameterDescriptor) -> Any:
        if not desc.read_only:
            self.dynamic.add(name)
        try:
            return self.node.declare_parameter(name, default, desc).value
        except InvalidParameterValueException as exc:
            self.errors.append(f"{name}: {exc}")
        except InvalidParameterTypeException as exc:
            self.errors.append(f"{name}: wrong type ({exc})")
        except ParameterException as exc:
            self.errors.append(f"{name}: {exc}")
        return default

    def float(self, name: str, default: float, lo: float, hi: float, description: str,
              open_low: bool = False, dynamic: bool = False) -> float:
        """A double in [lo, hi] (or (lo, hi]); an integer value (e.g. ``-p rate:=300``) is accepted
        as the same double."""
        rng = FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)
        extra = f"{'>' if open_low else '≥'} {lo} and ≤ {hi}"
        d = ParameterDescriptor(name=name, type=ParameterType.PARAMETER_DOUBLE, description=description,
                                additional_constraints=extra, floating_point_range=[rng], read_only=not dynamic,
                                dynamic_typing=True)
        value = self._declare(name, float(default), d)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.errors.append(f"{name}: wrong type (expected a number, got {value!r})")
            return float(default)
        value = float(value)
        if not (lo <= value <= hi) or value != value:
            self.errors.append(f"{name}: {value} is outside [{lo}, {hi}]")
        elif open_low and value <= lo:
            self.errors.append(f"{name}: must be > {lo}, got {value}")
        self._bounds[name] = (float(lo), float(hi), open_low)
        return value

    def int(self, name: str, default: int, lo: int, hi: int, description: str, dynamic: bool = False) -> int:
        rng = IntegerRange(from_value=int(lo), to_value=int(hi), step=1)
        d = ParameterDescriptor(name=name, type=ParameterType.PARAMETER_INTEGER, description=description,
                                additional_constraints=f"integer in [{lo}, {hi}]", integer_range=[rng],
                                read_only=not dynamic)
        return cast(builtins.int, self._declare(name, int(default), d))

    def bool(self, name: str, default: bool, description: str) -> bool:
        d = ParameterDescriptor(name=name, type=ParameterType.PARAMETER_BOOL, description=description, read_only=True)
        return cast(builtins.bool, self._declare(name, bool(default), d))

    def str(self, name: str, default: str, description: str, choices: Optional[Sequence[str]] = None,
            dynamic: builtins.bool = False) -> builtins.str:
        d = ParameterDescriptor(name=name, type=ParameterType.PARAMETER_STRING, description=description,
                                additional_constraints=f"one of {', '.join(choices)}" if choices else "",
                                read_only=not dynamic)
        if choices:
            self._choices[name] = tuple(choices)
        value = self._declare(name, str(default), d)
        if choices and value not in choices:
            self.errors.append(f"{name}: must be one of {', '.join(choices)}, got {value!r}")
        return cast(builtins.str, value)

    def floats(self, name: builtins.str, default: Sequence[builtins.float], description: builtins.str, length: Optional[builtins.int] = None,
               dynamic: builtins.bool = False) -> list[builtins.float]:
        d = ParameterDescriptor(name=name, type=ParameterType.PARAMETER_DOUBLE_ARRAY, description=description,
                                read_only=not dynamic)
        value = self._declare(name, [float(v) for v in default], d)
        value = [float(v) for v in value]
        if length is not None and len(value) != length:
            self.errors.append(f"{name}: needs {length} values, got {len(value)}")
        return value

    def is_double(self, name: builtins.str) -> builtins.bool:
        return name in self._bounds

    def runtime_value(self, name: builtins.str, value: Any) -> Any:
        """A run-time value of a dynamic parameter, checked as at start-up (type, range, choices);
        raises ValueError naming the parameter. rclpy checks the descriptor's range too; this
        also covers open ranges, NaN and choices, and turns integers of double parameters into
        floats."""
        if name in self._bounds:
            lo, hi, open_low = self._bounds[name]
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"{name}: wrong type (expected a number, got {value!r})")
            value = float(value)
            if not lo <= value <= hi or (open_low and value <= lo):  # (NaN fails both comparisons)
                raise ValueError(f"{name}: {value} is outside {'(' if open_low else '['}{lo}, {hi}]")
        if name in self._choices and value not in self._choices[name]:
            raise ValueError(f"{name}: must be one of {', '.join(self._choices[name])}, got {value!r}")
        return value

    def fail(self, name: builtins.str, reason: builtins.str) -> None:
        self.errors.append(f"{name}: {reason}")

    def check(self) -> None:
        if self.errors:
            raise StartupError("bad parameters: " + "; ".join(self.errors))
