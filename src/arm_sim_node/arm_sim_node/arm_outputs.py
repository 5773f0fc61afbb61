"""What the arm node publishes of its body, in lockstep and in real time alike: the tick pₜ of a
step on arm/disturbance, a step's results (arm/joint_states, arm/pen, the pen trace, and the pen
sensor's reading of step t − k on arm/pen_measured, stamped with the step it belongs to), ros2_control's
joint_states (name, position, velocity, effort; only while somebody reads it), and the real-time
timing on ``/diagnostics``."""

from __future__ import annotations

import numpy as np

from pcaif_model.body import BodyState
from pcaif_model.episode import ArmSimulator
from pcaif_model.sensing import PenSensor
from pcaif_ros.convert import (
    JointStatesOut,
    LineStripOut,
    PointOut,
    VectorOut,
    to_stamp,
    to_time,
)
from pcaif_ros.episodes import EpisodeInfo
from pcaif_ros.node_base import GraphNode

__all__ = ["ArmOutputs"]


class ArmOutputs:
    """The arm's publishers and their messages (made once, filled per step)."""

    def __init__(self, node: GraphNode, plant: ArmSimulator, names: list[str], sensor: PenSensor, markers: bool) -> None:
        self.plant, self.sensor, self.markers = plant, sensor, markers
        self.readings: list[np.ndarray] = []  # this episode's sensor readings, by step
        self.out_p, self.out_joints, self.out_pen = VectorOut(names), VectorOut(names), PointOut()
        self.out_states, self.out_measured = JointStatesOut(plant.body.joint_names), PointOut()
        self.marker = LineStripOut("pen_trace", 1, (0.9, 0.2, 0.1))
        self.pub_p = node.publisher("p")
        self.pub_joints = node.publisher("joints")
        self.pub_states = node.publisher("joint_states")
        self.pub_pen = node.publisher("pen")
        self.pub_measured = node.publisher("pen_measured")
        self.pub_marker = node.publisher("pen_marker")
        self.pub_diagnostics = node.publisher("diagnostics")  # clock realtime only

    def begin(self, episode: int, steps: int) -> None:
        """A new episode: the sensor's noise for it, no readings, an empty trace."""
        self.sensor.begin([episode], steps)
        self.readings = []
        self.marker.reset()

    def tick(self, info: EpisodeInfo, t: int) -> None:
        """pₜ, the tick of step t (the disturbance of the motor output at step t)."""
        self.pub_p.send(self.out_p, to_stamp(info.stamp_of(t)), self.plant.disturbance(t)[0])

    def joint_states(self, stamp_ns: int, state: BodyState) -> None:
        """ros2_control's joint_states of ``state`` (only while it has a reader)."""
        if self.pub_states.heard:
            self.pub_states.publish(self.out_states.fill(to_time(stamp_ns), state.position[0], state.velocity[0],
                                                         state.effort[0]))

    def rest_state(self, info: EpisodeInfo, realtime: bool) -> None:
        """joint_states of the body at rest, before step 0: stamped one step period before it in
        lockstep (the state "after step −1"), with the body's clock (step 0's stamp) in real time."""
        st = self.plant.state
        if st is not None:
            self.joint_states(info.stamp0_ns if realtime else info.stamp0_ns - info.dt_ns, st)

    def step(self, info: EpisodeInfo, t: int, joints: np.ndarray, pen: np.ndarray, joint_states: bool) -> None:
        """Step t's results, stamped with its stamp: arm/joint_states, ros2_control's joint_states
        (lockstep: per step; real time: at the control rate instead), arm/pen, the trace, and the
        sensor's reading of step t − k on arm/pen_measured."""
        here = to_stamp(info.stamp_of(t))
        self.pub_joints.send(self.out_joints, here, joints[0])
        if joint_states:
            assert self.plant.state is not None  # executed
            self.joint_states(info.stamp_of(t), self.plant.state)
        self.pub_pen.send(self.out_pen, here, pen[0])
        if self.markers:
            self.marker.append(pen[0])
            if self.pub_marker.heard:
                self.pub_marker.publish(self.marker.message(here))
        self.readings.append(self.sensor.measure(t, pen)[0])
        s = t - self.sensor.config.delay
        if s >= 0:  # the reading of step s arrives now, stamped with the step it belongs to
            self.pub_measured.send(self.out_measured, to_stamp(info.stamp_of(s)), self.readings[s])
