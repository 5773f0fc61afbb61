"""One source for every parameter: a config dataclass field carries its default, its range and
its description (``dataclasses.field`` metadata), and everything else is made from it: the ROS
parameter declarations (``pcaif_ros.params``), the nodes' ``config/*.yaml``, the command-line
options that mirror them, the docs' parameter tables (``scripts/gen_params.py``), and the checks
of a value before anything starts (:func:`check_value`).

    @dataclass(frozen=True)
    class PerturbationConfig:
        sigma2: float = parameter(0.0, "σ² of the perturbation", lo=0.0, hi=100.0)

    like(PerturbationConfig, "sigma2", dynamic=True)   # the same parameter in a node's set

:func:`specs` lists a dataclass's parameters (:class:`Spec`: name, default, kind, range,
choices, description) in field order. Pure Python: no ROS import.
"""

from __future__ import annotations

import array
import dataclasses
import difflib
import enum
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

__all__ = ["Range", "Spec", "parameter", "like", "specs", "spec_of", "check_value", "closest", "KINDS"]

_KEY = "pcaif_parameter"
KINDS = ("double", "integer", "bool", "string", "double_array")  # the ROS parameter types used


@dataclass(frozen=True)
class Range:
    """What a parameter may take beside its type: [lo, hi] (or (lo, hi] with ``open_low``) for
    numbers, ``choices`` for strings, ``length`` for arrays; ``dynamic``: it may be set between
    episodes (``ros2 param set``); read-only after start-up otherwise."""

    description: str
    lo: float | None = None
    hi: float | None = None
    open_low: bool = False
    choices: tuple[str, ...] = ()
    length: int | None = None
    dynamic: bool = False


@dataclass(frozen=True)
class Spec:
    """One parameter: its name, default (as ROS holds it: an enum as its value, a tuple as a list),
    kind (one of :data:`KINDS`) and :class:`Range`."""

    name: str
    default: Any
    kind: str
    range: Range

    @property
    def description(self) -> str:
        return self.range.description

    @property
    def dynamic(self) -> bool:
        return self.range.dynamic

    def constraint(self) -> str:
        """The range in words, e.g. '≥ 0 and ≤ 100', 'one of white, offset'."""
        r = self.range
        if r.choices:
            return f"one of {', '.join(r.choices)}"
        if self.kind == "integer":
            return f"integer in [{_int(r.lo)}, {_int(r.hi)}]"
        if self.kind == "double":
            return f"{'>' if r.open_low else '≥'} {_num(r.lo)} and ≤ {_num(r.hi)}"
        if self.kind == "double_array" and r.length is not None:
            return f"{r.length} numbers"
        return ""


def _num(x: float | None) -> str:
    return "" if x is None else f"{x:g}"


def _int(x: float | None) -> str:
    return "" if x is None else str(int(x))


def parameter(default: Any, description: str, *, lo: float | None = None, hi: float | None = None,
              open_low: bool = False, choices: Sequence[str] = (), length: int | None = None,
              dynamic: bool = False) -> Any:
    """A dataclass field with its default, range and description. An enum default takes its
    members' values as ``choices``; numbers need ``lo`` and ``hi``."""
    if isinstance(default, enum.Enum) and not choices:
        choices = tuple(str(m.value) for m in type(default))
    if isinstance(default, (int, float)) and not isinstance(default, (bool, enum.Enum)) and (lo is None or hi is None):
        raise TypeError(f"a numeric parameter needs lo and hi ({description!r})")
    rng = Range(description, lo, hi, open_low, tuple(choices), length, dynamic)
    return dataclasses.field(default=default, metadata={_KEY: rng})


def like(cls: type, name: str, *, default: Any = dataclasses.MISSING, suffix: str = "", **changes: Any) -> Any:
    """The field ``name`` of the config dataclass ``cls`` as a field of another (a node's parameter
    set): the same default, range and description, with ``changes`` (e.g. ``dynamic=True``,
    ``default=...``); ``suffix`` is appended to the description."""
    f = _field(cls, name)
    rng = f.metadata[_KEY]
    if suffix:
        changes["description"] = rng.description + suffix
    if default is dataclasses.MISSING:
        default = f.default
    return dataclasses.field(default=default, metadata={_KEY: dataclasses.replace(rng, **changes)})


def _field(cls: type, name: str) -> dataclasses.Field[Any]:
    for f in dataclasses.fields(cls):
        if f.name == name:
            if _KEY not in f.metadata:
                raise TypeError(f"{cls.__name__}.{name} is not declared with parameter()")
            return f
    raise AttributeError(f"{cls.__name__} has no field {name!r}")


def _kind(default: Any) -> str:
    if isinstance(default, bool):
        return "bool"
    if isinstance(default, (str, enum.Enum)):
        return "string"
    if isinstance(default, int):
        return "integer"
    if isinstance(default, float):
        return "double"
    if isinstance(default, (tuple, list)):
        return "double_array"
    raise TypeError(f"no ROS parameter type for the default {default!r}")


def _ros_value(default: Any) -> Any:
    if isinstance(default, enum.Enum):
        return default.value
    if isinstance(default, (tuple, list)):
        return [float(v) for v in default]
    return default


def specs(cls: type) -> tuple[Spec, ...]:
    """The parameters of a config dataclass, in field order (fields without metadata are not
    parameters)."""
    out = []
    for f in dataclasses.fields(cls):
        if _KEY in f.metadata:
            if f.default is dataclasses.MISSING:
                raise TypeError(f"{cls.__name__}.{f.name}: a parameter needs a default")
            out.append(Spec(f.name, _ros_value(f.default), _kind(f.default), f.metadata[_KEY]))
    return tuple(out)


def spec_of(cls: type, name: str) -> Spec:
    return next(s for s in specs(cls) if s.name == _field(cls, name).name)


def check_value(spec: Spec, value: Any) -> Any:
    """``value`` as the parameter takes it (an integer for a double becomes the double, a tuple a
    list of floats), or ValueError naming the parameter and what is wrong (type, NaN, range,
    choices, length)."""
    name, r = spec.name, spec.range
    if spec.kind == "double":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{name}: wrong type (expected a number, got {value!r})")
        value = float(value)
        if not math.isfinite(value):
            raise ValueError(f"{name}: must be a finite number, got {value}")
        lo = float(r.lo) if r.lo is not None else -math.inf
        hi = float(r.hi) if r.hi is not None else math.inf
        if not lo <= value <= hi:
            raise ValueError(f"{name}: {value} is outside {'(' if r.open_low else '['}{lo}, {hi}]")
        if r.open_low and value <= lo:
            raise ValueError(f"{name}: must be > {lo}, got {value} (outside ({lo}, {hi}])")
        return value
    if spec.kind == "integer":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"{name}: wrong type (expected an integer, got {value!r})")
        if (r.lo is not None and value < r.lo) or (r.hi is not None and value > r.hi):
            raise ValueError(f"{name}: {value} is outside [{_int(r.lo)}, {_int(r.hi)}]")
        return value
    if spec.kind == "bool":
        if not isinstance(value, bool):
            raise ValueError(f"{name}: wrong type (expected true or false, got {value!r})")
        return value
    if spec.kind == "string":
        if not isinstance(value, str):
            raise ValueError(f"{name}: wrong type (expected a string, got {value!r})")
        if r.choices and value not in r.choices:
            raise ValueError(f"{name}: must be one of {', '.join(r.choices)}, got {value!r}")
        return value
    if isinstance(value, array.array):  # rclpy hands a double array over as array('d')
        value = value.tolist()
    if not isinstance(value, (list, tuple)) or any(isinstance(v, bool) or not isinstance(v, (int, float))
                                                    for v in value):
        raise ValueError(f"{name}: wrong type (expected a list of numbers, got {value!r})")
    out = [float(v) for v in value]
    if not all(math.isfinite(v) for v in out):
        raise ValueError(f"{name}: the values must be finite numbers, got {value!r}")
    if r.length is not None and len(out) != r.length:
        raise ValueError(f"{name}: needs {r.length} values, got {len(out)}")
    return out


def closest(name: str, names: Iterable[str]) -> str:
    """' (did you mean X?)' for the closest of ``names`` (difflib), or ''."""
    near = difflib.get_close_matches(name, sorted(names), n=1, cutoff=0.6)
    return f" (did you mean {near[0]}?)" if near else ""
