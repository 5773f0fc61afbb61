"""Errors of the bag tools. All are ``ValueError``s, so ``pcaif`` prints them and exits with 2."""

from __future__ import annotations

__all__ = ["BagError", "UnknownTypeError", "RecorderError"]


class BagError(ValueError):
    """A bag that cannot be read or used: the message names the file and the problem."""


class UnknownTypeError(BagError):
    """A message type that neither the type store nor an installed interface package defines."""


class RecorderError(BagError):
    """The recorder cannot start or cannot write (existing bag, unwritable directory, full disk)."""
