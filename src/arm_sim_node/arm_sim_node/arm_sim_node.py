"""arm_sim node: the 3-DoF planar arm (a thin adapter over ``pcaif_model.episode.ArmSimulator``).

Its body (``body``): the kinematic arm (θ and the pen at once), or the MuJoCo arm
(:mod:`pcaif_model.mujoco_body`: ``mjcf``, ``kp``, ``kv``, ``physics_step``) whose physics runs
step_period seconds per step (a whole number of physics steps, refused at start otherwise).

It owns time and episodes. On episode/start ("b", "b 4" or "b 4 run=ID", optionally "steps=N" for an
episode of N steps instead of ``steps``; with a ``run_id``
parameter set, only a start carrying that id is acted on, any other is rejected) it draws the episode's disturbances
(the paper's N(0, σ²·I) added to the motor output for t > t₀, seeded by [seed, episode]; σ², t₀,
seed, the kind, T and the body's link lengths can be set between episodes), chooses
the episode's stamps (stamp0 + t·dt) and announces them on episode/begin, then ticks step 0 by
publishing arm/disturbance p₀. Each motor/target m*ₜ with step t's stamp is executed: it publishes
arm/disturbance pₜ₊₁ (the tick of the next step; optionally paced at ``rate`` Hz), then
arm/joint_states, ros2_control's joint_states (name, position, velocity, effort; also the body at rest
at each begin, stamped one step period before step 0), arm/pen, arm/pen_trace
and the pen sensor's reading of step t − k on
arm/pen_measured (noise σ = ``sensor_sigma`` seeded by [sensor_seed, episode], k = ``sensor_delay``;
stamped with the step it belongs to: :mod:`pcaif_model.sensing`). After the last step: a ``done`` status with the
per-step latencies. An m*ₜ with a stamp of no step of its episodes (or of a step ahead of the
lockstep) is foreign and rejected. No m*ₜ within ``timeout``: the episode is aborted (``aborted`` status, error log);
so is the running episode named by an episode/cancel ("4" or "4 run=ID"; reason: cancelled).
With ``clock`` realtime the body runs on the wall clock instead and never waits (:mod:`arm_sim_node.realtime`).
"""

from __future__ import annotations

import time
from typing import Any

from rclpy.timer import Timer
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from arm_sim_node.arm_outputs import ArmOutputs
from arm_sim_node.bodies import (
    BodyRefused,
    describe,
    ignored,
    make_body,
    mujoco_body,
    mujoco_config,
    relinked,
)
from arm_sim_node.parameters import ArmSimParameters
from arm_sim_node.realtime import RealtimeArm
from pcaif_model.arm import Arm
from pcaif_model.episode import ArmSimulator, PerturbationConfig
from pcaif_model.sensing import PenSensor, SensorConfig
from pcaif_ros import topics
from pcaif_ros.clocked_body import check_control_grid
from pcaif_ros.convert import Rejected, joint_names, stamp_ns, vector_in
from pcaif_ros.episodes import CancelRequest, EpisodeInfo, StartRequest
from pcaif_ros.node_base import GraphNode, declare_arm, run_node
from pcaif_ros.params import StartupError
from pcaif_ros.scheduler import AwaitedSteps, Policy, Verdict
from pcaif_ros.status import StatusEvent


class ArmSimNode(GraphNode):
    node_name = "arm_sim"

    def __init__(self) -> None:
        super().__init__(self.node_name)

        P = self.params
        v = P.read(ArmSimParameters)
        self.steps, sigma2, t0, seed, kind = v.steps, v.sigma2, v.t0, v.seed, v.perturbation
        self.rate, step_period, self.timeout, self.markers = v.rate, v.step_period, v.timeout, v.publish_markers
        sensor_sigma, sensor_delay, sensor_seed = v.sensor_sigma, v.sensor_delay, v.sensor_seed
        arm = declare_arm(P, v)
        pert = sensor = None
        try:
            pert = PerturbationConfig(sigma2=sigma2, t0=t0, seed=seed, kind=kind)
        except ValueError as exc:
            P.fail("sigma2/t0/seed", str(exc))
        try:
            sensor = PenSensor(SensorConfig(sigma=sensor_sigma, delay=sensor_delay, seed=sensor_seed))
        except ValueError as exc:
            P.fail("sensor_sigma/sensor_delay/sensor_seed", str(exc))
        body = None
        try:
            body = make_body(arm, v) if arm is not None else None
        except BodyRefused as exc:
            P.fail(exc.parameter, str(exc))
        P.check()
        assert arm is not None and pert is not None and sensor is not None  # P.check() refused the start otherwise
        for name in ignored(v):
            self.get_logger().warning(f"{name} = {getattr(v, name)!r} is ignored: body is 'kinematic'")
        self.mujoco_config = mujoco_config(v) if v.body == "mujoco" else None
        self.dt_ns = int(round(step_period * 1e9))
        if self.dt_ns <= 0:
            raise StartupError(f"bad parameters: step_period: {step_period} s is below 1 ns")
        self.plant = ArmSimulator(arm, pert, body=body, step_period=step_period)
        self.names = joint_names(arm.n_joints)
        self.outputs = ArmOutputs(self, self.plant, self.names, sensor, self.markers)
        self.pub_begin = self.publisher("begin")
        self.subscribe("start", self._on_start)
        self.subscribe("cancel", self._on_cancel)
        self.subscribe("m_star", self._on_m_star)
        self.create_timer(min(0.1, self.timeout / 4.0), self._check_timeout)
        self.schedule = AwaitedSteps("m_star", self.timeout)
        self.policy = Policy.parse(v.clock)
        if self.policy is Policy.REALTIME:
            try:
                check_control_grid(step_period, v.control_rate)
            except ValueError as exc:
                raise StartupError(f"bad parameters: {exc}") from None
        self.realtime = (RealtimeArm(self, self.plant, self.outputs, v.control_rate, v.physics_step)
                         if self.policy is Policy.REALTIME else None)
        self.counter = 0
        self.last_end_ns = 0
        self._pace_timer: Timer | None = None
        self.get_logger().info(f"arm ready: {arm.n_joints} joints, T={self.steps}, σ²={sigma2}, t₀={t0}, seed={seed}, "
                               f"rate={self.rate or 'free'}, dt={step_period} s, body {describe(self.mujoco_config)}, "
                               f"clock {self.policy.value}"
                               + (f" (control rate {v.control_rate:g} Hz)" if self.realtime else ""))
        self.allow_dynamic()

    # -- run-time parameters (between episodes) ----------------------------------------------------
    def busy(self) -> str | None:
        info = self.realtime.schedule.info if self.realtime is not None else self.schedule.info
        return f"episode {info.episode} is running" if info is not None else None

    def reconfigure(self, values: dict[str, Any]) -> None:
        v = self.current(("steps", "sigma2", "t0", "seed", "perturbation", "link_lengths", "sensor_sigma",
                          "sensor_delay", "sensor_seed"), values)
        pert = PerturbationConfig(sigma2=float(v["sigma2"]), t0=int(v["t0"]), seed=int(v["seed"]),
                                  kind=str(v["perturbation"]))
        sensor = SensorConfig(sigma=float(v["sensor_sigma"]), delay=int(v["sensor_delay"]), seed=int(v["sensor_seed"]))
        arm = self.plant.arm
        if "link_lengths" in values:
            arm = self._body(values["link_lengths"])
        new_body = None
        if arm is not self.plant.arm and self.mujoco_config is not None:
            if self.mujoco_config.mjcf:
                raise ValueError(f"link_lengths: the MJCF file {self.mujoco_config.mjcf} fixes the body's links")
            new_body = mujoco_body(arm, self.mujoco_config)
        self.plant.perturbation = pert
        self.plant.arm = arm
        if new_body is not None:
            self.plant.body = new_body
        self.outputs.sensor = PenSensor(sensor)
        self.steps = int(v["steps"])

    def _body(self, lengths: Any) -> Arm:
        """The arm with other link lengths (:func:`~arm_sim_node.bodies.relinked`), or ValueError."""
        body = relinked(self.plant.arm, lengths)
        self.get_logger().info(f"body changed: link lengths {self.plant.arm.config.link_lengths} → "
                               f"{body.config.link_lengths}")
        return body

    # -- episodes -----------------------------------------------------------------------------
    def _on_start(self, msg: String) -> None:
        try:
            start = StartRequest.parse(msg.data)
        except ValueError as exc:
            self.get_logger().error(str(exc))
            self.status(StatusEvent.ERROR, reason=str(exc))
            return
        if not self.owns("start", start.run_id):
            return
        letter, index = start.letter, start.episode
        if self.schedule.running or (self.realtime is not None and self.realtime.schedule.running):
            self._abort(f"superseded by a new start ({msg.data!r})")
        episode = self.counter if index is None else index
        self.counter = episode + 1
        stamp0 = (self.realtime.stamp0(self.last_end_ns) if self.realtime is not None  # the rest state's stamp
                  else max(self.wall_ns(), self.last_end_ns + self.dt_ns))  # follows the last's
        steps = self.steps if start.steps is None else start.steps
        info = EpisodeInfo(episode=episode, letter=letter, steps=steps, stamp0_ns=stamp0, dt_ns=self.dt_ns,
                           run_id=self.run_id)
        if self.realtime is not None:
            self.realtime.begin(info)
        else:
            self.schedule.begin(info)
            self.plant.begin([episode], steps)
        self.refresh_writers()
        self.outputs.begin(episode, steps)
        self.last_end_ns = info.end_ns
        self.latency_us: list[int] = []
        self.pub_begin.publish(String(data=info.to_json()))
        self.outputs.rest_state(info, realtime=self.realtime is not None)
        self.status(StatusEvent.BEGIN, episode=episode, letter=letter, steps=steps, stamp0_ns=stamp0, dt_ns=self.dt_ns)
        self.get_logger().info(f"episode {episode}: letter '{letter}', {steps} steps")
        self.wall0 = time.monotonic()
        if self.realtime is None:
            self._tick()

    def _on_cancel(self, msg: String) -> None:
        try:
            cancel = CancelRequest.parse(msg.data)
        except ValueError as exc:
            self.get_logger().error(str(exc))
            self.status(StatusEvent.ERROR, reason=str(exc))
            return
        info = self.realtime.schedule.info if self.realtime is not None else self.schedule.info
        if self.owns("cancel", cancel.run_id) and info is not None and info.episode == cancel.episode:
            self._abort("cancelled")

    def _tick(self) -> None:
        """Publish pₜ, the tick of step t."""
        if self._pace_timer is not None:
            self._pace_timer.cancel()
            self.destroy_timer(self._pace_timer)
            self._pace_timer = None
        info, t = self.schedule.info, self.schedule.t
        if info is None:
            return
        self.outputs.tick(info, t)
        self.schedule.touch()
        if t == 0:
            self.step_start = time.monotonic()

    def _on_m_star(self, msg: JointState) -> None:
        try:
            m_star = vector_in(msg, len(self.names), topics.topic("m_star").name, self.names)
        except Rejected as exc:
            self.rejected("m_star", exc)
            return
        if self.realtime is not None:
            self.not_used(self.realtime.command(stamp_ns(msg.header.stamp), m_star))
            return
        adm = self.schedule.offer(stamp_ns(msg.header.stamp))
        if adm.verdict is not Verdict.READY:
            self.not_used(adm)
            return
        info, t = self.schedule.info, adm.step
        assert info is not None and t is not None  # READY: the awaited step of the running episode
        now = time.monotonic()
        self.latency_us.append(int((now - self.step_start) * 1e6))
        self.step_start = now
        joints, pen = self.plant.execute(m_star[None, :])
        done = self.schedule.advance()
        if done is None:
            if self.rate > 0:
                delay = self.wall0 + (t + 1) / self.rate - time.monotonic()
                if delay > 0:
                    self._pace_timer = self.create_timer(delay, self._tick)
                else:
                    self._tick()
            else:
                self._tick()
        self.outputs.step(info, t, joints, pen, joint_states=True)
        if done is not None:
            wall = time.monotonic() - self.wall0
            self.status(StatusEvent.DONE, episode=info.episode, letter=info.letter, steps=info.steps, wall_s=wall,
                        latency_us=self.latency_us, **self.counts.as_dict())
        else:
            self.schedule.touch()

    def _abort(self, reason: str) -> None:
        self._aborted(self.realtime.abort() if self.realtime is not None else self.schedule.abort(), reason)

    def _aborted(self, ended: tuple[EpisodeInfo, int] | None, reason: str) -> None:
        assert ended is not None  # aborts happen during an episode
        info, step = ended
        if self._pace_timer is not None:
            self._pace_timer.cancel()
        msg = f"episode {info.episode} ('{info.letter}') aborted at step {step}: {reason}"
        self.get_logger().error(msg)
        self.status(StatusEvent.ABORTED, episode=info.episode, letter=info.letter, step=step, reason=msg)

    def _check_timeout(self) -> None:
        if self._pace_timer is not None:  # a paced tick is due: no input is awaited yet
            return
        late = self.schedule.overdue()
        if late is not None:
            self._aborted(late, f"no {topics.topic('m_star').name} (m*) for step {late[1]} within {self.timeout} s "
                          "(the controller waits for visual/prediction, motor/prediction and arm/disturbance; "
                          "see its report on episode/status)")


def main(args: list[str] | None = None) -> int:
    return run_node(ArmSimNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
