"""Processes the graph runner starts end with it, even when it is killed (SIGKILL, a crash) and
cannot stop them: the runner names itself in ``$PCAIF_PARENT_PID``, and a node, the recorder or
the live-view bridge whose parent is no longer that process shuts down as on SIGTERM (the recorder
finalising its bag). A node started any other way (``ros2 run``, a launch file) has no such
variable and lives as long as it is told to. And a process that crashes in native code says where,
as does one that hangs when it is sent :data:`DUMP_SIGNAL` (:func:`enable_faulthandler`): the
runner sends it to a node that did not stop in time, before killing it."""

from __future__ import annotations

import contextlib
import faulthandler
import io
import os
import signal
from collections.abc import Callable, MutableMapping

__all__ = ["PARENT_ENV", "DUMP_SIGNAL", "adopt", "parent_gone", "enable_faulthandler"]

PARENT_ENV = "PCAIF_PARENT_PID"
DUMP_SIGNAL = signal.SIGUSR1  # prints every thread's Python stack to stderr (a node's log) and goes on


def adopt(env: MutableMapping[str, str]) -> None:
    """Mark ``env``, the environment of processes this one starts, as theirs to end with."""
    env[PARENT_ENV] = str(os.getpid())


def parent_gone() -> Callable[[], bool]:
    """A check, cheap enough for every spin: True once the process named by $PCAIF_PARENT_PID is
    no longer this process's parent (it died and the process was re-parented); without the
    variable, always False. The variable is taken out of the environment: a process this one
    starts has another parent and must not inherit the watch."""
    value = os.environ.pop(PARENT_ENV, "")
    if not value.isdigit():
        return lambda: False
    expected = int(value)
    return lambda: os.getppid() != expected


def enable_faulthandler() -> None:
    """A crash in native code (rcl, DDS, numpy) prints the Python stack of every thread to stderr (a
    node's log) instead of ending the process with a bare signal, and :data:`DUMP_SIGNAL` prints it
    without ending the process; once per process."""
    if not faulthandler.is_enabled():
        with contextlib.suppress(AttributeError, ValueError, io.UnsupportedOperation):  # stderr without a file
            faulthandler.enable()
            faulthandler.register(DUMP_SIGNAL, all_threads=True)
