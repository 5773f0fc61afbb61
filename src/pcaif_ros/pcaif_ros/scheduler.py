"""The step scheduler: when a node of the graph runs step t of an episode, and what it does with
a message that does not belong to that step. Pure bookkeeping over stamps (no ROS import): the
nodes are I/O shells that hand it stamps and run what it says is ready.

Two kinds of node, one rule set each:

- :class:`AwaitedSteps`: a node that waits for one step at a time, the arm (m*ₜ) and the PC-RNN
  nodes (their target). Its one input of step t is caused by its own output of step t, so the
  only input it may use is the awaited one: a stamp of an earlier step of its episodes is *stale*
  (an aborted episode's leftovers, a late duplicate; ignored and counted), any other stamp — off
  the episodes' grids, before the first episode, or ahead of the lockstep — is *foreign*
  (rejected and counted). No input within ``timeout`` s aborts the episode.
- :class:`JoinedSteps`: the controller, which joins several inputs by exact stamp (oᵛₜ, mₜ, pₜ)
  from different writers. The inputs of an episode's first steps may come before that episode's
  begin (the arm's begin and its tick travel on different topics): inputs later than the current
  episode wait for the next begin, which rejects those off its grid. Steps controlled before
  their begin are counted for their episode when it comes (:mod:`pcaif_ros.tally`). A step whose
  inputs do not all come within ``timeout`` is reported once, naming what is missing.

:class:`Policy` names the scheduling policy, the nodes' ``clock`` parameter:

- ``LOCKSTEP`` (the default): every step waits for its inputs, so the graph computes exactly what
  the in-process core does; an input that does not come within ``timeout`` aborts or is reported.
- ``REALTIME``: the steps follow the wall clock. Step t of an episode is due by its *deadline*,
  the stamp of step t + 1 (stamp0 + (t + 1)·dt: the stamps are the system clock's, ``wall``, in
  ns), and nothing waits beyond it. An input of step t that comes after the deadline is *missed*
  (:attr:`Verdict.MISSED`, counted in ``misses``); :meth:`AwaitedSteps.due` and
  :meth:`JoinedSteps.due` hand the node the steps whose deadline passed without their inputs, which
  it runs without them (a PC-RNN: its posterior without a target; the controller: on the latest
  inputs of the episode). The body's side, which ticks the steps and never waits, is
  :class:`pcaif_ros.clocked_body.ClockedSteps`. No timeouts: a deadline replaces them.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

from pcaif_ros.episodes import EpisodeInfo, EpisodeStamps
from pcaif_ros.join import StampJoin
from pcaif_ros.tally import EpisodeTally, EpisodeTracking

__all__ = ["Policy", "Verdict", "Admission", "Overdue", "AwaitedSteps", "JoinedSteps", "WallClock"]

Clock = Callable[[], float]
WallClock = Callable[[], int]  # the system clock in ns, the stamps' time base (REALTIME's deadlines)


class Policy(Enum):
    LOCKSTEP = "lockstep"  # every step waits for its inputs: exact parity with the core
    REALTIME = "realtime"  # steps follow the wall clock; late inputs are missed deadlines

    @classmethod
    def parse(cls, text: str) -> Policy:
        try:
            return cls(text)
        except ValueError:
            raise ValueError(f"clock must be one of {', '.join(p.value for p in cls)}, got {text!r}") from None


class Verdict(Enum):
    READY = "ready"  # the step's inputs are complete: run it now
    WAITING = "waiting"  # kept: the step waits for its other inputs (or for its episode's begin)
    STALE = "stale"  # a leftover of an earlier step or episode: ignored, counted
    FOREIGN = "foreign"  # cannot come from the graph's own publishers: rejected, counted
    MISSED = "missed"  # REALTIME: its step's deadline has passed: run the step without it, counted


@dataclass(frozen=True)
class Admission:
    """What the scheduler made of one input (``key`` at ``stamp``)."""

    verdict: Verdict
    key: str
    stamp: int
    reason: str = ""  # why it is foreign
    step: int | None = None  # READY: the step index in the current episode (None: not known yet)
    inputs: dict[str, Any] = field(default_factory=dict)  # READY: every input of the step, by key


@dataclass(frozen=True)
class Overdue:
    """A step that waited longer than the timeout for ``missing`` (``have``: what came)."""

    stamp: int
    step: int | None
    episode: EpisodeInfo | None
    have: tuple[str, ...] = ()
    missing: tuple[str, ...] = ()


class AwaitedSteps:
    """The episode a one-input node is in and the step it awaits (see the module's docstring)."""

    def __init__(self, key: str, timeout: float, policy: Policy = Policy.LOCKSTEP,
                 clock: Clock = time.monotonic, wall: WallClock = time.time_ns) -> None:
        self.key, self.timeout, self.policy, self.clock, self.wall = key, float(timeout), policy, clock, wall
        self.info: EpisodeInfo | None = None
        self.t = 0
        self.misses = 0  # REALTIME: steps of the current episode run without their input
        self.history = EpisodeStamps()
        self.since = clock()

    @property
    def running(self) -> bool:
        return self.info is not None

    def begin(self, info: EpisodeInfo) -> None:
        """Episode ``info`` begins (an episode still running is dropped): step 0 is awaited."""
        self.history.begin(info)
        self.info, self.t, self.misses = info, 0, 0
        self.touch()

    def touch(self) -> None:
        """Progress: the timeout counts from now."""
        self.since = self.clock()

    def awaited(self) -> int | None:
        """The stamp of the awaited step (None between episodes)."""
        return self.info.stamp_of(self.t) if self.info is not None else None

    def offer(self, stamp: int) -> Admission:
        """An input stamped ``stamp``: READY when it is the awaited step's, else STALE or FOREIGN."""
        info = self.info
        if info is not None and stamp == info.stamp_of(self.t):
            if self._past_deadline(info):
                self.misses += 1
                return Admission(Verdict.MISSED, self.key, stamp, step=self.t)
            return Admission(Verdict.READY, self.key, stamp, step=self.t)
        if self.history.foreign(stamp, info, self.t):
            return Admission(Verdict.FOREIGN, self.key, stamp, f"stamp {stamp} is no step of this node's episodes so far")
        return Admission(Verdict.STALE, self.key, stamp)

    def advance(self) -> EpisodeInfo | None:
        """The awaited step ran: await the next; the episode when that was its last step (it ends)."""
        info = self.info
        assert info is not None, "advance() outside an episode"
        self.t += 1
        self.touch()
        if self.t < info.steps:
            return None
        self.info = None
        return info

    def abort(self) -> tuple[EpisodeInfo, int] | None:
        """End the running episode now: (the episode, the step it was at), or None."""
        info, self.info = self.info, None
        return (info, self.t) if info is not None else None

    def _past_deadline(self, info: EpisodeInfo) -> bool:
        return self.policy is Policy.REALTIME and self.wall() > info.stamp_of(self.t + 1)

    def due(self) -> Admission | None:
        """REALTIME: the awaited step once its deadline has passed without its input (MISSED,
        counted: the node runs it without the input and advances); None otherwise."""
        info = self.info
        if info is None or not self._past_deadline(info):
            return None
        self.misses += 1
        return Admission(Verdict.MISSED, self.key, info.stamp_of(self.t), step=self.t)

    def overdue(self) -> tuple[EpisodeInfo, int] | None:
        """LOCKSTEP: the running episode, aborted, when its awaited input did not come within the
        timeout (REALTIME: never; :meth:`due` instead)."""
        if self.policy is Policy.REALTIME or self.info is None or self.clock() - self.since <= self.timeout:
            return None
        return self.abort()


class JoinedSteps:
    """The steps of a node that joins several inputs by stamp (see the module's docstring)."""

    def __init__(self, keys: Sequence[str], timeout: float, policy: Policy = Policy.LOCKSTEP,
                 clock: Clock = time.monotonic, wall: WallClock = time.time_ns) -> None:
        self.keys, self.timeout, self.policy, self.clock, self.wall = tuple(keys), float(timeout), policy, clock, wall
        self.join = StampJoin(self.keys, clock=clock)
        self.misses = 0  # REALTIME: steps of the current episode run on the latest inputs (deadline passed)
        self.latest: dict[str, Any] = {}  # REALTIME: the latest input of each key in the current episode
        self.info: EpisodeInfo | None = None
        self.history = EpisodeStamps()
        self.tracking = EpisodeTracking()
        self.done_stamp = -1  # stamp of the last step run
        self.last_input = float("-inf")

    def begin(self, info: EpisodeInfo) -> tuple[list[Admission], EpisodeTally | None]:
        """Episode ``info`` begins. Returns the inputs held before it that are no step of it
        (STALE or FOREIGN, dropped), and the episode's tally if the steps run before its begin
        completed it."""
        self.info = info
        dropped = []
        for stamp in [s for s in self.join.pending() if s < info.end_ns and info.step_of(s) is None]:
            foreign = stamp >= info.stamp0_ns or self.history.foreign(stamp, None, 0)
            for key in self.join.discard(stamp):
                dropped.append(Admission(Verdict.FOREIGN, key, stamp, f"stamp {stamp} is no step of episode "
                                         f"{info.episode} or before") if foreign else Admission(Verdict.STALE, key, stamp))
        self.history.begin(info)
        self.misses, self.latest = 0, {}
        return dropped, self.tracking.begin(info)

    def offer(self, key: str, stamp: int, value: Any) -> Admission:
        """Input ``key`` of the step at ``stamp``: READY (with the step's inputs) when it completes
        the step, WAITING when the step waits for more, else STALE or FOREIGN; REALTIME: MISSED for
        an input of a step past its deadline (not used: :meth:`due` runs the step)."""
        info = self.info
        if info is not None and stamp < info.end_ns:
            if stamp < info.stamp0_ns and not self.history.foreign(stamp, None, 0):
                return Admission(Verdict.STALE, key, stamp)  # a late input of an earlier episode
            step = info.step_of(stamp)
            if step is not None and self.policy is Policy.REALTIME and self.wall() > stamp + info.dt_ns:
                self.last_input = self.clock()
                return Admission(Verdict.MISSED, key, stamp, step=step)
            if step is None or stamp <= self.done_stamp:
                return Admission(Verdict.FOREIGN, key, stamp,
                                 f"stamp {stamp} is no step of episode {info.episode} still to control")
        self.last_input = self.clock()
        try:
            inputs = self.join.add(key, stamp, value)
        except ValueError as exc:
            return Admission(Verdict.FOREIGN, key, stamp, str(exc))
        if info is not None and info.step_of(stamp) is not None:
            self.latest[key] = value
        if inputs is None:
            return Admission(Verdict.WAITING, key, stamp)
        return Admission(Verdict.READY, key, stamp, step=self.step_of(stamp), inputs=inputs)

    def due(self, before: int | None = None) -> list[Admission]:
        """REALTIME: the steps of the current episode that have not run and whose deadline has
        passed (or that come before the stamp ``before``: a later step is about to run), in step
        order, each MISSED (counted) with the inputs to run it on: those of the step that came,
        and the latest of the episode for the others (a key with none yet is absent)."""
        info = self.info
        if self.policy is not Policy.REALTIME or info is None:
            return []
        now, out = self.wall(), []
        if self.done_stamp >= info.end_ns:
            return []  # a step past the episode has run (the next episode's, ahead of its begin): all is done
        t = info.step_of(self.done_stamp) if self.done_stamp >= info.stamp0_ns else -1
        t = (t if t is not None else -1) + 1
        while t < info.steps and (now > info.stamp_of(t + 1) or (before is not None and info.stamp_of(t) < before)):
            stamp = info.stamp_of(t)
            self.misses += 1
            self.done_stamp = stamp
            out.append(Admission(Verdict.MISSED, "", stamp, step=t, inputs={**self.latest, **self.join.take(stamp)}))
            t += 1
        return out

    def step_of(self, stamp: int) -> int | None:
        return self.info.step_of(stamp) if self.info is not None else None

    def starts_episode(self, stamp: int) -> bool:
        """Whether the step at ``stamp`` is step 0 of the current episode, or the first step past
        it (its begin not here yet)."""
        info = self.info
        if info is not None and stamp < info.end_ns:
            return info.step_of(stamp) == 0
        return self.done_stamp < (info.end_ns if info is not None else 0)

    def ran(self, stamp: int, error_sq: float, active: bool) -> EpisodeTally | None:
        """The step at ``stamp`` ran (with its tracking error and whether control fired); the
        episode's tally when it was the episode's last step."""
        self.done_stamp = max(self.done_stamp, stamp)
        return self.tracking.account(self.info, stamp, error_sq, active)

    def feedback(self, key: str, stamp: int) -> Admission:
        """A message about a step this node ran (the pen's): STALE or FOREIGN when it is none."""
        if self.history.foreign(stamp, None, 0):
            return Admission(Verdict.FOREIGN, key, stamp, f"stamp {stamp} is no step this controller commanded")
        return Admission(Verdict.STALE, key, stamp)

    def busy(self, held: bool) -> str | None:
        """Why the node is in an episode (``held``: a step of it waits for something else), or
        None. Inputs silent for longer than the timeout (an aborted episode's leftovers) do not
        count."""
        if self.clock() - self.last_input > self.timeout:
            return None
        info = self.info
        if len(self.join) or self.tracking.holding or held:
            return "a step is in progress" + (f" (episode {info.episode} or the next)" if info else "")
        if info is not None and self.tracking.tally.steps < info.steps:
            return f"episode {info.episode} is running (step {self.tracking.tally.steps} of {info.steps})"
        return None

    def overdue(self) -> list[Overdue]:
        """LOCKSTEP: the steps whose inputs did not all come within the timeout, each reported once
        (they are kept: a late input still completes its step). REALTIME: none (:meth:`due`)."""
        if self.policy is Policy.REALTIME:
            return []
        return [Overdue(stamp, self.step_of(stamp), self.info, tuple(have), tuple(missing))
                for stamp, have, missing in self.join.expired(self.timeout)]
