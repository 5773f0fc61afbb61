"""A message from the YAML values of ``ros2 topic pub``: the semantics of
``rosidl_runtime_py.set_message_fields`` (not in the PyPI wheels this project installs): a mapping
of field names, nested mappings for nested messages, lists for sequences and arrays (of numbers or
of nested mappings), ``header: auto`` and ``stamp: now`` filled with the publisher's clock at every
publish. An unknown field raises AttributeError, a value of the wrong kind TypeError / ValueError."""

from __future__ import annotations

import array
import importlib
from collections.abc import Callable, Mapping
from functools import partial
from typing import Any

import numpy
import yaml
from rosidl_parser.definition import AbstractNestedType, NamespacedType

__all__ = ["parse_values", "set_message_fields"]


def parse_values(text: str) -> dict[str, Any]:
    """The YAML argument of ``ros2 topic pub`` as a mapping (ValueError with the reason if not)."""

    try:
        values = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark is not None else ""
        reason = getattr(exc, "problem", None) or " ".join(str(exc).split())
        raise ValueError(f"The passed value is not valid YAML: {reason}{where}") from None
    if values is None:  # '' (an empty argument): the default message
        values = {}
    if not isinstance(values, dict):
        raise ValueError("The passed value needs to be a dictionary in YAML format")
    return values


def _slot_types(msg: Any) -> dict[str, Any]:
    return dict(zip(msg.get_fields_and_field_types().keys(), msg.SLOT_TYPES))


def _element_class(rosidl_type: object) -> Any:
    """The message class of the elements of a sequence / array of messages, else None."""

    if isinstance(rosidl_type, AbstractNestedType) and isinstance(rosidl_type.value_type, NamespacedType):
        t = rosidl_type.value_type
        return getattr(importlib.import_module(".".join(t.namespaces)), t.name)
    return None


def _qualified(cls: type) -> str:
    return f"{cls.__module__}.{cls.__name__}"


def set_message_fields(msg: Any, values: Mapping[str, Any], expand_header_auto: bool = False,
                       expand_time_now: bool = False) -> list[Callable[[Any], None]]:
    """Fill ``msg`` from ``values``; returns the setters of the time fields given as 'auto' / 'now'
    (call each with a builtin_interfaces Time)."""
    stamps: list[Callable[[Any], None]] = []

    def fill(target: Any, vals: Any) -> None:
        if not hasattr(vals, "items"):
            raise TypeError(f"Value '{vals}' is expected to be a dictionary but is a {type(vals).__name__}")
        for name, value in vals.items():
            current = getattr(target, name)  # AttributeError: the message has no such field
            kind = type(current)
            qualified = _qualified(kind)
            new: Any
            if kind is array.array:
                new = array.array(current.typecode, value)
            elif kind.__module__ == "numpy" and kind.__name__ == "ndarray":

                new = numpy.array(value, dtype=current.dtype)
            elif type(value) is kind:
                new = value
            elif expand_header_auto and qualified == "std_msgs.msg._header.Header" and value == "auto":
                stamps.append(partial(setattr, current, "stamp"))
                continue
            elif expand_time_now and qualified == "builtin_interfaces.msg._time.Time" and value == "now":
                stamps.append(partial(setattr, target, name))
                continue
            else:
                try:
                    new = kind(value)
                except TypeError:  # a nested message from a mapping
                    new = kind()
                    fill(new, value)
            element = _element_class(_slot_types(target)[name])
            if element is not None:
                for i, item in enumerate(new):
                    sub = element()
                    fill(sub, item)
                    new[i] = sub
            setattr(target, name, new)

    fill(msg, values)
    return stamps
