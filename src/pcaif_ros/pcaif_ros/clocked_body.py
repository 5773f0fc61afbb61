"""The body's side of the REALTIME policy (:mod:`pcaif_ros.scheduler`): the steps of an episode on
the wall clock, for the node that owns time and never waits (the arm).

Step t's window is [Wₜ, Wₜ₊₁), Wₜ = stamp0 + t·dt on the system clock (``wall``, ns; the stamps'
time base). :meth:`ClockedSteps.ticks` names the boundaries the clock has passed: at boundary t the
node publishes the tick of step t (and the measured state of step t − 1), and step t − 1's window
closes: it is *missed* when no command of step t − 1 came in it (counted; the body held its last
command all along). Boundary T (the number of steps) ends the episode. A command of step t is
taken when it comes within its window (READY, its latency from the tick recorded); one that comes
later is MISSED (late, not used); a second one of a step, or one of an earlier episode, STALE;
one of a step not ticked yet or off the episodes' grids, FOREIGN. Pure bookkeeping, no ROS import.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from pcaif_ros.episodes import EpisodeInfo, EpisodeStamps
from pcaif_ros.scheduler import Admission, Verdict, WallClock

__all__ = ["Boundary", "StepTiming", "ClockedSteps", "check_control_grid"]


def check_control_grid(step_period: float, control_rate: float) -> None:
    """The step's boundaries must fall on control ticks: ``step_period`` a whole number of control
    periods (1/``control_rate``); else a ValueError naming both and what would do (each step's tick
    would come up to a control period late)."""
    periods = step_period * control_rate
    if round(periods) < 1 or abs(periods - round(periods)) > 1e-6 * periods:
        k = max(1, round(periods))
        raise ValueError(f"clock realtime: step_period {step_period:g} s is no whole number of control periods "
                         f"(control_rate {control_rate:g} Hz: {1.0 / control_rate:g} s), so each step's tick would come "
                         f"up to a control period late; take step_period {k / control_rate:g} s (k/control_rate) or "
                         f"control_rate {k / step_period:g} Hz (k/step_period)")


@dataclass(frozen=True)
class StepTiming:
    """How step ``step`` went: the latency (ns) from its tick to its command, None when missed."""

    step: int
    latency_ns: int | None

    @property
    def missed(self) -> bool:
        return self.latency_ns is None


@dataclass(frozen=True)
class Boundary:
    """Boundary ``t`` passed at ``wall_ns``: the tick of step t (t < steps) and the end of step
    t − 1 (``closed``, None at t = 0); ``last``: t = steps, the episode is over; ``misses``: the
    episode's steps missed up to it."""

    t: int
    wall_ns: int
    closed: StepTiming | None
    last: bool
    misses: int  # the episode's steps missed up to this boundary


class ClockedSteps:
    """The steps of the body's episodes on the wall clock (see the module's docstring)."""

    def __init__(self, key: str, wall: WallClock = time.time_ns) -> None:
        self.key, self.wall = key, wall
        self.info: EpisodeInfo | None = None
        self.history = EpisodeStamps()
        self.ticked = -1  # the last boundary passed
        self.tick_ns: dict[int, int] = {}  # step -> wall time of its tick
        self.latency_ns: dict[int, int] = {}  # step -> latency of its command, for the steps commanded
        self.misses = 0  # steps of the current episode without a command in their window
        self.late = 0  # commands of the current episode that came after their window

    @property
    def running(self) -> bool:
        return self.info is not None

    def begin(self, info: EpisodeInfo) -> None:
        """Episode ``info`` begins (one still running is dropped): its boundaries are to come."""
        self.history.begin(info)
        self.info, self.ticked, self.misses, self.late = info, -1, 0, 0
        self.tick_ns, self.latency_ns = {}, {}

    def abort(self) -> tuple[EpisodeInfo, int] | None:
        """End the running episode now: (the episode, the step it was at), or None."""
        info, self.info = self.info, None
        return (info, max(self.ticked, 0)) if info is not None else None

    def ticks(self) -> list[Boundary]:
        """The boundaries the wall clock has passed since the last call, in order (the last ends
        the episode: the scheduler then waits for the next begin)."""
        info = self.info
        if info is None:
            return []
        now, out = self.wall(), []
        while self.ticked < info.steps and now >= info.stamp_of(self.ticked + 1):
            t = self.ticked = self.ticked + 1
            closed = None
            if t > 0:
                closed = StepTiming(t - 1, self.latency_ns.get(t - 1))
                self.misses += closed.missed
            if t < info.steps:
                self.tick_ns[t] = now
            out.append(Boundary(t, now, closed, t == info.steps, self.misses))
        if self.ticked == info.steps:
            self.info = None
        return out

    def offer(self, stamp: int) -> Admission:
        """A command stamped ``stamp`` (see the module's docstring for the verdicts)."""
        info = self.info
        step = info.step_of(stamp) if info is not None else None
        if info is None or step is None:
            if self.history.foreign(stamp, None, 0):
                return Admission(Verdict.FOREIGN, self.key, stamp, f"stamp {stamp} is no step of this body's episodes")
            if info is None and self._last_steps(stamp):
                self.late += 1  # the last step's command after the episode's end
                return Admission(Verdict.MISSED, self.key, stamp)
            return Admission(Verdict.STALE, self.key, stamp)
        if step > self.ticked:
            return Admission(Verdict.FOREIGN, self.key, stamp, f"stamp {stamp} is step {step}, not ticked yet "
                             f"(the clock is at step {self.ticked})")
        if step in self.latency_ns:
            return Admission(Verdict.STALE, self.key, stamp)
        now = self.wall()  # one reading: the latency is that of the moment the window is checked
        if step < self.ticked or now >= info.stamp_of(step + 1):  # its window has closed
            self.late += 1
            return Admission(Verdict.MISSED, self.key, stamp, step=step)
        self.latency_ns[step] = now - self.tick_ns[step]
        return Admission(Verdict.READY, self.key, stamp, step=step)

    def _last_steps(self, stamp: int) -> bool:
        """Whether ``stamp`` is a step of the episode that ended last (its command came too late)."""
        last = self.history.last
        return last is not None and last.step_of(stamp) is not None
