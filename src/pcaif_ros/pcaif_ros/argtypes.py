"""argparse types shared by the ``pcaif`` subcommands (core, graph, bag): values are checked as
they are parsed, so a bad one is a usage error naming it."""

from __future__ import annotations

import argparse
from collections.abc import Callable

from pcaif_model.preprocessing import parse_letters
from pcaif_model.validation import check_finite_scalar

__all__ = ["Registrar", "letters_argument", "finite_float"]

# what a package that adds ``pcaif`` subcommands is given (pcaif_apps.cli.register): it calls it with
# the command's name, its help, what adds its arguments and what runs it (its exit status)
Registrar = Callable[[str, str, Callable[[argparse.ArgumentParser], None], Callable[[argparse.Namespace], int]], None]


def letters_argument(text: str) -> tuple[str, ...]:
    """argparse type for letters: "a,b,c", "abc", or "all" (the data set's 20 letters)."""
    try:
        return parse_letters(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def finite_float(text: str) -> float:
    """argparse type for a finite number."""
    try:
        return check_finite_scalar("value", text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
