"""A body that is not arm_sim_node, for tests: it speaks only ros2_control's two topics plus what
the lockstep episode protocol strictly needs.

    in:  forward_position_controller/commands   std_msgs/Float64MultiArray, joint positions θ (rad)
         episode/start                          std_msgs/String ("a 0 run=ID")
    out: joint_states                           sensor_msgs/JointState (name, position, velocity, effort)
         episode/begin                          std_msgs/String, the episode's stamps (EpisodeInfo JSON;
                                                stamp0 a step period after the last episode's end: stamps
                                                never repeat)
         arm/disturbance                        the tick of each step (p = 0: no perturbation)
         episode/status                         rejected commands, and done at the episode's end

Every command is checked (pcaif_model.position_commands): a wrong length, NaN or infinite one is
rejected, counted and reported, the body holds its last set-point and keeps waiting for the step's
command (commands carry no stamp, so a rejected one is no step's); values outside the joint ranges
are clamped and counted. A valid command is the awaited step's: the body runs one step period
towards it, publishes joint_states stamped with the step, then the next tick. At each begin it
sends joint_states of the body at rest, stamped one step period before step 0, as arm_sim_node does
in lockstep: the state a controller with forward_model = dynamics starts step 0 from.

    python tests/external_body.py --run-id ID [--body kinematic|mujoco] [--step-period S] [--readers N]
"""

from __future__ import annotations

import argparse
import signal
import sys
import time

import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String

from pcaif_model.arm import Arm
from pcaif_model.body import KinematicBody
from pcaif_model.mujoco_body import MujocoBody
from pcaif_model.position_commands import PositionCommands
from pcaif_ros import topics
from pcaif_ros.convert import JointStatesOut, VectorOut, to_time
from pcaif_ros.episodes import EpisodeInfo, StartRequest
from pcaif_ros.qos import qos_of
from pcaif_ros.status import StatusEvent, StatusMessage

NAME = "external_body"


class ExternalBody(Node):
    def __init__(self, run_id: str, body: str, step_period: float, readers: int = 3) -> None:
        super().__init__(NAME)
        arm = Arm()
        self.body = MujocoBody(arm) if body == "mujoco" else KinematicBody(arm)
        self.commands = PositionCommands(self.body.joint_map)
        self.run_id, self.dt_ns, self.step_period = run_id, int(round(step_period * 1e9)), step_period
        self.info: EpisodeInfo | None = None
        self.t = 0
        self.last_end_ns = 0
        self.readers = readers
        pub = {k: self.create_publisher(_type(k), topics.topic(k).name, qos_of(topics.topic(k)))
               for k in ("joint_states", "begin", "p", "status")}
        self.pub = pub
        self.out_states, self.out_p = JointStatesOut(self.body.joint_names), VectorOut(self.body.joint_names)
        t = topics.topic("commands")
        self.create_subscription(Float64MultiArray, t.name, self._on_command, qos_of(t))
        t = topics.topic("start")
        self.create_subscription(String, t.name, self._on_start, qos_of(t))

    def ready(self) -> bool:
        """``readers`` read its begin (the three nodes, and a runner if there is one), the controller its
        ticks and sends it commands."""
        return (self.pub["begin"].get_subscription_count() >= self.readers and self.pub["p"].get_subscription_count() >= 1
                and self.count_publishers(self.resolve_topic_name(topics.topic("commands").name)) >= 1)

    def _status(self, event: StatusEvent, **fields) -> None:
        self.pub["status"].publish(String(data=StatusMessage.now(NAME, event, self.run_id, **fields).to_json()))

    def _on_start(self, msg: String) -> None:
        start = StartRequest.parse(msg.data)
        if start.run_id != self.run_id:
            return
        self.info = EpisodeInfo(episode=start.episode or 0, letter=start.letter, steps=start.steps or 20,
                                stamp0_ns=max(self.get_clock().now().nanoseconds, self.last_end_ns + self.dt_ns),
                                dt_ns=self.dt_ns, run_id=self.run_id)
        self.last_end_ns = self.info.end_ns  # stamps never repeat: the next episode (and its rest state) after this one
        rest = self.body.reset(1)
        self.commands.reset()
        self.t = 0
        self.pub["begin"].publish(String(data=self.info.to_json()))
        self._joint_states(self.info.stamp0_ns - self.dt_ns, rest)  # the body at rest, "after step −1"
        self._tick()

    def _joint_states(self, stamp_ns: int, state) -> None:
        self.pub["joint_states"].publish(self.out_states.fill(to_time(stamp_ns), state.position[0], state.velocity[0],
                                                              state.effort[0]))

    def _tick(self) -> None:
        assert self.info is not None
        zero = np.zeros(len(self.body.joint_names))
        self.pub["p"].publish(self.out_p.fill(to_time(self.info.stamp_of(self.t)), zero))

    def _on_command(self, msg: Float64MultiArray) -> None:
        out = self.commands.offer(msg.data)
        if out.rejected is not None:
            self.get_logger().warning(f"rejected a command: {out.rejected}; holding {out.theta.tolist()}")
            self._status(StatusEvent.REJECTED, topic=topics.topic("commands").name, reason=out.rejected,
                         count=self.commands.rejected)
            return
        info = self.info
        if info is None:
            return
        self.body.command(out.theta[None, :])
        self._joint_states(info.stamp_of(self.t), self.body.advance(self.step_period))
        self.t += 1
        if self.t < info.steps:
            self._tick()
        else:
            self._status(StatusEvent.DONE, episode=info.episode, letter=info.letter, steps=info.steps,
                         rejected=self.commands.rejected, clamped=self.commands.clamped)
            self.get_logger().info(f"episode {info.episode} ('{info.letter}'): {info.steps} steps; commands rejected "
                                   f"{self.commands.rejected}, values clamped {self.commands.clamped} so far")
            self.info = None


def _type(key: str):
    return JointState if topics.topic(key).type == topics.JSTATE else String


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--run-id", required=True)
    p.add_argument("--body", choices=("kinematic", "mujoco"), default="kinematic")
    p.add_argument("--step-period", type=float, default=0.01)
    p.add_argument("--readers", type=int, default=3, help="readers of episode/begin to wait for (3 nodes, +1 runner)")
    a, ros_args = p.parse_known_args(argv)
    # SIGINT and SIGTERM only note the request, and the loop looks at it at least every 50 ms: a
    # signal that rclpy's own handler turns into a guard condition was once not seen by a spin that
    # waits without a timeout, and the body never stopped
    stop: list[int] = []
    rclpy.init(args=["external_body", *ros_args], signal_handler_options=SignalHandlerOptions.NO)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, frame: stop.append(signum))
    node = ExternalBody(a.run_id, a.body, a.step_period, a.readers)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    deadline = time.monotonic() + 60
    while not stop and not node.ready() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    print("external body ready" if node.ready() else "external body: the graph never matched", flush=True)
    try:
        while not stop and rclpy.ok():
            executor.spin_once(timeout_sec=0.05)
    except ExternalShutdownException:
        pass
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
