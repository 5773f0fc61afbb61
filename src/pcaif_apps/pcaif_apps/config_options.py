"""Command-line options made from a config dataclass's parameters (:mod:`pcaif_model.parameters`):
the default, the choices, the range check and the help text come from the field, so an option
and the configuration it fills cannot disagree (``pcaif train-visual``, ``pcaif train-motor``)."""

from __future__ import annotations

import argparse
import dataclasses
from collections.abc import Callable, Mapping
from typing import Any, TypeVar

from pcaif_model.parameters import Spec, check_value, spec_of

__all__ = ["add_config_options", "config_from", "config_over"]

T = TypeVar("T")


def _parser_of(spec: Spec) -> Callable[[str], Any]:
    convert: Callable[[str], Any] = int if spec.kind == "integer" else float

    def parse(text: str) -> Any:
        try:
            return check_value(spec, convert(text))
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc) if "wrong type" not in str(exc) else
                                             f"not a number: {text!r}") from None

    parse.__name__ = spec.kind  # argparse names the type in its messages
    return parse


def add_config_options(p: argparse.ArgumentParser, cls: type, flags: Mapping[str, str], recipe: str = "") -> None:
    """One option per ``flags`` entry (field name -> option string, e.g. ``{"n_hidden": "--hidden"}``).
    With ``recipe`` (what chooses the base configuration, for the help text) an option left out is
    None, and :func:`config_over` takes the base's value."""
    for name, flag in flags.items():
        s = spec_of(cls, name)
        shown = f"{s.default:g}" if s.kind == "double" else f"{s.default}"
        kwargs: dict[str, Any] = {"default": None if recipe else s.default, "dest": name,
                                  "help": f"{s.description} (default {shown}{', ' + recipe if recipe else ''})"}
        if s.range.choices:
            kwargs["choices"] = s.range.choices
        elif s.kind in ("integer", "double"):
            kwargs["type"] = _parser_of(s)
        p.add_argument(flag, **kwargs)


def config_from(args: argparse.Namespace, cls: type[T], flags: Mapping[str, str]) -> T:
    """The configuration of the options added by :func:`add_config_options`."""
    return cls(**{name: getattr(args, name) for name in flags})


def config_over(args: argparse.Namespace, base: T, flags: Mapping[str, str]) -> T:
    """``base`` with every option of ``flags`` that was given (not None) in its place."""
    given = {name: getattr(args, name) for name in flags if getattr(args, name) is not None}
    return dataclasses.replace(base, **given)  # type: ignore[type-var]
