"""The arm node with ``clock`` realtime: the body on the wall clock, never waiting.

At an episode's start the arm announces stamps on the system clock a little ahead (stamp0 = now +
the first whole number of control periods of at least 20 ms, so the begin reaches every node
before step 0) and starts a timer at ``control_rate``. Each control tick
(:class:`~pcaif_ros.clocked_body.ClockedSteps` says which step boundaries the clock has passed):

- at boundary t the body's physics is run to exactly Wₜ = stamp0 + t·dt, step t − 1's results
  (arm/joint_states, arm/pen, the sensor's reading: the measured state) and the tick pₜ of step t
  are published, and step t − 1's timing on ``/diagnostics`` (its latency from its tick to its
  command, or the miss: no command in its window, the body held its last command);
- ros2_control's ``joint_states`` of the body at Wₜ is published just before that tick (the state
  the controller's correction through the body's dynamics starts step t from); then the physics
  runs on to now, and ``joint_states`` is published again if the body's clock moved, stamped with
  it (stamp0 + its physics time). At the begin the body at rest, stamped stamp0.

A command m*ₜ that comes within step t's window is sent to the body at once (the physics is run to
that moment first); a later one is counted (late) and not used. After boundary T: a ``done``
status with the latencies (µs), the misses and the late commands; the timer stops until the next
episode (:class:`pcaif_model.plant.ClockedPlant` runs the body).
"""

from __future__ import annotations

import math
import time

import numpy as np
from rclpy.timer import Timer

from arm_sim_node.arm_outputs import ArmOutputs
from pcaif_model.body import BodyState
from pcaif_model.episode import ArmSimulator
from pcaif_model.plant import ClockedPlant
from pcaif_ros.clocked_body import Boundary, ClockedSteps
from pcaif_ros.diagnostics import DiagnosticsOut
from pcaif_ros.episodes import EpisodeInfo
from pcaif_ros.node_base import GraphNode
from pcaif_ros.scheduler import Admission, Verdict
from pcaif_ros.status import StatusEvent

__all__ = ["RealtimeArm", "LEAD_S"]

LEAD_S = 0.02  # at least this long between the begin and step 0
DIAGNOSTIC_KEYS = ("episode", "step", "latency_ms", "missed", "misses", "late_commands")


class RealtimeArm:
    """The arm node's real-time episodes (see the module's docstring): ``node``'s clock and
    timers, ``plant`` run on the wall clock, ``outputs`` publish what it does."""

    def __init__(self, node: GraphNode, plant: ArmSimulator, outputs: ArmOutputs, control_rate: float,
                 physics_step: float) -> None:
        self.node, self.outputs = node, outputs
        self.schedule = ClockedSteps("m_star", wall=self.wall)
        self.plant = ClockedPlant(plant, physics_step)
        self.period_ns = int(round(1e9 / control_rate))
        self.diagnostics = DiagnosticsOut(outputs.pub_diagnostics, node.node_name, DIAGNOSTIC_KEYS)
        self.timer: Timer | None = None
        self.wall0 = 0.0
        self.states_stamp = 0  # the stamp of the last joint_states sent

    def wall(self) -> int:
        """The system clock (ns), the stamps' time base."""
        return self.node.wall_ns()

    def stamp0(self, earliest: int) -> int:
        """Step 0's stamp for an episode starting now (not before ``earliest``, the last one's end)."""
        lead = self.period_ns * math.ceil(LEAD_S * 1e9 / self.period_ns)
        return max(self.wall() + lead - 200_000, earliest)  # the control tick comes just after each boundary

    def begin(self, info: EpisodeInfo) -> None:
        self.schedule.begin(info)
        self.plant.begin([info.episode], info.steps)
        self.states_stamp = info.stamp0_ns  # the body at rest, stamped step 0's stamp, comes with the begin
        self.wall0 = time.monotonic()
        self._stop_timer()
        self.timer = self.node.create_timer(self.period_ns / 1e9, self.control)

    def _stop_timer(self) -> None:
        if self.timer is not None:
            self.timer.cancel()
            self.node.destroy_timer(self.timer)
            self.timer = None

    def abort(self) -> tuple[EpisodeInfo, int] | None:
        self._stop_timer()
        return self.schedule.abort()

    def seconds(self, info: EpisodeInfo, wall_ns: int) -> float:
        """Time since step 0 (s) of a wall time."""
        return (wall_ns - info.stamp0_ns) / 1e9

    def control(self) -> None:
        """One control tick: the boundaries passed, then the body run to now (see the module)."""
        info = self.schedule.info
        if info is None:
            return
        for b in self.schedule.ticks():
            self._boundary(info, b)
        if self.schedule.info is None:
            return
        now = self.wall()
        state = self.plant.advance_to(self.seconds(info, now))
        if now >= info.stamp0_ns:
            self._joint_states(info, state)

    def _joint_states(self, info: EpisodeInfo, state: BodyState) -> None:
        """ros2_control's joint_states of the body now, stamped with its clock (once per physics time)."""
        stamp = info.stamp0_ns + int(round(self.plant.time * 1e9))
        if self.outputs.pub_states.heard and stamp > self.states_stamp:
            self.states_stamp = stamp
            self.outputs.joint_states(stamp, state)

    def _boundary(self, info: EpisodeInfo, b: Boundary) -> None:
        node = self.node
        state = self.plant.advance_to(b.t * info.dt_ns / 1e9)
        if not b.last:  # the state at Wₜ, then the tick: it starts the step's critical path
            self._joint_states(info, state)
            self.outputs.tick(info, b.t)
        if b.closed is not None:
            self.outputs.step(info, b.closed.step, state.position, state.pen, joint_states=False)
            latency = b.closed.latency_ns
            values = {"episode": info.episode, "step": b.closed.step,
                      "latency_ms": f"{latency / 1e6:.3f}" if latency is not None else "",
                      "missed": int(b.closed.missed), "misses": b.misses,
                      "late_commands": self.schedule.late}
            what = (f"step {b.closed.step}: command {latency / 1e6:.2f} ms after its tick" if latency is not None
                    else f"step {b.closed.step} missed: no command in its window, the body held its last command")
            self.diagnostics.publish(b.wall_ns, what, values, warn=b.closed.missed)
        if not b.last:
            return
        self._stop_timer()
        latency_us = [int(v // 1000) for _, v in sorted(self.schedule.latency_ns.items())]
        node.status(StatusEvent.DONE, episode=info.episode, letter=info.letter, steps=info.steps,
                    wall_s=time.monotonic() - self.wall0, latency_us=latency_us, clock="realtime",
                    missed=self.schedule.misses, late_commands=self.schedule.late, **node.counts.as_dict())
        if self.schedule.misses:
            node.get_logger().warning(f"episode {info.episode}: {self.schedule.misses} of {info.steps} steps missed "
                                      f"their deadline ({self.schedule.late} commands came late)")

    def command(self, stamp: int, m_star: np.ndarray) -> Admission:
        """A command m*: sent to the body at once when it is in its step's window (READY)."""
        info = self.schedule.info
        if info is not None:  # the boundaries the clock has passed first (this node's timer may lag the clock)
            for b in self.schedule.ticks():
                self._boundary(info, b)
        adm = self.schedule.offer(stamp)
        if adm.verdict is Verdict.READY and info is not None:
            self.plant.command(m_star[None, :], self.seconds(info, self.wall()))
        return adm
