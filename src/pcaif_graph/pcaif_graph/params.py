"""Parameter declaration with descriptors (description, range, read-only) and validation.

Every value is checked at start-up: a wrong type, a value outside its range or a value a core
class refuses is collected with its reason, and :meth:`Params.check` raises :class:`StartupError`
naming every bad parameter; the node then logs it and exits with status 2. Parameters are
read-only after start-up (restart the node to change them): a running episode never sees a
half-changed configuration.
"""

from __future__ import annotations

from typing import Optional, Sequence

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterException,
)

__all__ = ["StartupError", "Params"]


class StartupError(RuntimeError):
    """The node cannot start (bad parameter, unreadable model); the message says why."""


class Params:
    def __init__(self, node) -> None:
        self.node = node
        self.errors: list[str] = []

    def _declare(self, name: str, default, desc: ParameterDescriptor):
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
              open_low: bool = False) -> float:
        """A double in [lo, hi] (or (lo, hi]); an integer value (e.g. ``-p rate:=300``) is accepted
        as the same double."""
        rng = FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)
        extra = f"{'>' if open_low else '≥'} {lo} and ≤ {hi}"
        d = ParameterDescriptor(name=name, type=ParameterType.PARAMETER_DOUBLE, description=description,
                                additional_constraints=extra, floating_point_range=[rng], read_only=True,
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
        return value

    def int(self, name: str, default: int, lo: int, hi: int, description: str) -> int:
        rng = IntegerRange(from_value=int(lo), to_value=int(hi), step=1)
        d = ParameterDescriptor(name=name, type=ParameterType.PARAMETER_INTEGER, description=description,
                                additional_constraints=f"integer in [{lo}, {hi}]", integer_range=[rng], read_only=True)
        return self._declare(name, int(default), d)

    def bool(self, name: str, default: bool, description: str) -> bool:
        d = ParameterDescriptor(name=name, type=ParameterType.PARAMETER_BOOL, description=description, read_only=True)
        return self._declare(name, bool(default), d)

    def str(self, name: str, default: str, description: str, choices: Optional[Sequence[str]] = None) -> str:
        d = ParameterDescriptor(name=name, type=ParameterType.PARAMETER_STRING, description=description,
                                additional_constraints=f"one of {', '.join(choices)}" if choices else "",
                                read_only=True)
        value = self._declare(name, str(default), d)
        if choices and value not in choices:
            self.errors.append(f"{name}: must be one of {', '.join(choices)}, got {value!r}")
        return value

    def floats(self, name: str, default: Sequence[float], description: str, length: Optional[int] = None) -> list[float]:
        d = ParameterDescriptor(name=name, type=ParameterType.PARAMETER_DOUBLE_ARRAY, description=description,
                                read_only=True)
        value = self._declare(name, [float(v) for v in default], d)
        value = [float(v) for v in value]
        if length is not None and len(value) != length:
            self.errors.append(f"{name}: needs {length} values, got {len(value)}")
        return value

    def fail(self, name: str, reason: str) -> None:
        self.errors.append(f"{name}: {reason}")

    def check(self) -> None:
        if self.errors:
            raise StartupError("bad parameters: " + "; ".join(self.errors))
