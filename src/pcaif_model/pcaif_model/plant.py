"""The plant of the step protocol: the disturbance pₜ of each episode (the paper's perturbation)
and a body executing the commands, one step period per step (:mod:`pcaif_model.body`).

:class:`ArmSimulator` is what the arm node wraps and what :class:`pcaif_model.episode.EpisodeRunner`
steps in-process (lockstep: the body's clock is the steps'). :class:`ClockedPlant` runs its body
on a clock instead (real time: the arm node's wall clock): the body advances in whole physics
steps to the time it is asked for, and takes each command at the time it comes. :class:`LateBody`
is the in-process model of that: a body whose every command comes a fixed latency into its step
(the graph's tick-to-command latency), so the in-process runner can write as the graph does in
real time.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pcaif_model.arm import Arm
from pcaif_model.body import Body, BodyState, KinematicBody, check_dt
from pcaif_model.joint_map import JointMap
from pcaif_model.parameters import parameter
from pcaif_model.pcrnn import check_rate

__all__ = ["PerturbationConfig", "perturbation_noise", "ArmSimulator", "ClockedPlant", "LateBody", "DEFAULT_STEP_PERIOD"]


@dataclass(frozen=True)
class PerturbationConfig:
    """The paper's perturbation: pₜ ~ N(0, σ²·I) added to the motor output for t > t₀.
    Noise is drawn from ``numpy.random.default_rng([seed, episode])``, so every episode, in the
    graph or in-process, gets the same disturbance. ``kind``: ``"white"``, a fresh draw every
    step, or ``"offset"``, the draw of step t₀ + 1 held for every t > t₀ (the two readings of the
    paper's text)."""

    sigma2: float = parameter(0.0, "σ² of the perturbation N(0, σ²·I) added to the motor output", lo=0.0, hi=100.0)
    t0: int = parameter(10, "the perturbation applies for t > t₀", lo=-1, hi=1_000_000)
    seed: int = parameter(0, "seed of the perturbation (with the episode index)", lo=0, hi=2**31 - 1)
    kind: str = parameter("white", "'white': a fresh draw N(0, σ²·I) every step t > t₀; 'offset': one draw held "
                          "for every t > t₀", choices=("white", "offset"))

    def __post_init__(self) -> None:
        check_rate("sigma2", self.sigma2)
        if self.kind not in ("white", "offset"):
            raise ValueError(f"perturbation kind must be 'white' or 'offset', got {self.kind!r}")
        if int(self.t0) != self.t0 or self.t0 < -1:
            raise ValueError(f"t0 must be an integer ≥ −1, got {self.t0}")
        if int(self.seed) != self.seed or self.seed < 0:
            raise ValueError(f"perturbation seed must be an integer ≥ 0, got {self.seed}")


def perturbation_noise(cfg: PerturbationConfig, episode: int, steps: int, n_joints: int) -> np.ndarray:
    """(steps, n_joints) disturbance of one episode; zero rows for t ≤ t₀ or σ² = 0."""
    noise = np.zeros((steps, n_joints))
    if cfg.sigma2 > 0:
        rng = np.random.default_rng([int(cfg.seed), int(episode)])
        draw = rng.standard_normal((steps, n_joints)) * np.sqrt(cfg.sigma2)
        start = max(int(cfg.t0) + 1, 0)
        noise[start:] = draw[start:] if cfg.kind == "white" else draw[start : start + 1]
    return noise


# the step period of the data set's pace: 200 Hz recordings of 109–205 samples resampled to 60 steps,
# a letter in about 0.6 s
DEFAULT_STEP_PERIOD = 0.01


class ArmSimulator:
    """The plant: disturbances pₜ per episode and execution of joint commands by a body.

    ``body``: what executes the commands (:mod:`pcaif_model.body`); None, the kinematic arm
    ``arm`` (rebuilt when ``arm`` is replaced). Each step sends θ = offset + s·tanh(u) and
    advances the body by ``step_period`` seconds (lockstep: the body's clock is the steps')."""

    def __init__(self, arm: Arm, perturbation: PerturbationConfig | None = None,
                 body: Body | None = None, step_period: float = DEFAULT_STEP_PERIOD) -> None:
        self._own_body = body is None
        self.body: Body = KinematicBody(arm) if body is None else body
        if len(self.body.joint_names) != arm.n_joints:
            raise ValueError(f"a body of {len(self.body.joint_names)} joints for an arm of {arm.n_joints}")
        self._arm = arm
        self.perturbation = PerturbationConfig() if perturbation is None else perturbation
        self.step_period = check_dt(step_period)
        self._noise: np.ndarray | None = None
        self.state: BodyState | None = None

    @property
    def arm(self) -> Arm:
        return self._arm

    @arm.setter
    def arm(self, arm: Arm) -> None:
        self._arm = arm
        if self._own_body:
            self.body = KinematicBody(arm)

    def begin(self, episodes: list[int] | np.ndarray, steps: int) -> None:
        """Draw the disturbances of a batch of episodes (their indices seed the noise) and put
        the body at rest."""
        self._noise = np.stack(
            [perturbation_noise(self.perturbation, int(e), steps, self.arm.n_joints) for e in episodes]
        )
        self.state = self.body.reset(len(episodes))

    def disturbance(self, t: int) -> np.ndarray:
        """pₜ (B, J) for every episode of the batch."""
        if self._noise is None:
            raise RuntimeError("begin() an episode before asking for its disturbance")
        if not 0 <= t < self._noise.shape[1]:
            raise ValueError(f"step {t} outside the episode's {self._noise.shape[1]} steps")
        return self._noise[:, t]

    def execute(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Joint angles θ (B, J) and pen position (B, 2) one step period after sending joint
        commands u (B, J) (the kinematic body: θ(u) and f(u))."""
        self.body.command(self.body.joint_map.to_theta(u))
        self.state = self.body.advance(self.step_period)
        return self.state.position, self.state.pen


class ClockedPlant:
    """An :class:`ArmSimulator`'s body on a clock (real time): :meth:`advance_to` steps it, in whole
    ``physics_step`` s steps and under the set-point it holds, to a time (s since the episode's
    start); :meth:`command` advances it to the time the command comes, then sends θ(u). Before any
    command the body holds its rest posture; it holds each command until the next."""

    def __init__(self, plant: ArmSimulator, physics_step: float) -> None:
        self.plant = plant
        self.physics_step = check_dt(physics_step)
        self.steps = 0  # physics steps since the episode's start: the body's clock

    @property
    def time(self) -> float:
        """The body's clock (s since the episode's start)."""
        return self.steps * self.physics_step

    def begin(self, episodes: list[int] | np.ndarray, steps: int) -> BodyState:
        """The plant's :meth:`ArmSimulator.begin`: the body at rest at time 0."""
        self.plant.begin(episodes, steps)
        self.steps = 0
        assert self.plant.state is not None
        return self.plant.state

    def advance_to(self, t: float) -> BodyState:
        """The body's state at time ``t`` (the whole physics steps up to it; none when ``t`` is not
        later than the body's clock)."""
        state = self.plant.state
        if state is None:
            raise RuntimeError("begin() an episode before advancing the body")
        n = int(np.floor(t / self.physics_step + 1e-9)) - self.steps
        if n > 0:
            state = self.plant.state = self.plant.body.advance(n * self.physics_step)
            self.steps += n
        return state

    def command(self, u: np.ndarray, t: float) -> None:
        """Send the joint command u (B, J) at time ``t``: θ = offset + s·tanh(u) from then on."""
        self.advance_to(t)
        self.plant.body.command(self.plant.body.joint_map.to_theta(u))


class LateBody:
    """A :class:`~pcaif_model.body.Body` whose commands take effect ``latency`` s into the step
    period that follows them (real time in the graph: the command of step t reaches the body that
    long after step t's tick): ``advance(dt)`` runs ``latency`` s under the last command, then
    dt − ``latency`` s under the new one. ``latency`` is a number of seconds, or a callable asked
    once a step, after the command (a latency that varies: babbling for every latency,
    :mod:`pcaif_model.latency_dynamics`); :attr:`last_latency` is the one used last. For a MuJoCo
    body the latency and dt − latency must be whole numbers of physics steps (its ``advance``
    refuses them otherwise)."""

    def __init__(self, body: Body, latency: float | Callable[[], float]) -> None:
        self.body = body
        if not callable(latency) and not float(latency) >= 0:
            raise ValueError(f"latency must be ≥ 0 s, got {latency}")
        self.latency = latency
        self.last_latency = 0.0
        self._pending: np.ndarray | None = None

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self.body.joint_names

    @property
    def joint_map(self) -> JointMap:
        return self.body.joint_map

    @property
    def clamped(self) -> int:
        return self.body.clamped

    def reset(self, batch: int = 1) -> BodyState:
        self._pending = None
        return self.body.reset(batch)

    def command(self, theta: np.ndarray) -> None:
        self._pending = np.array(theta, dtype=np.float64)

    def advance(self, dt: float) -> BodyState:
        dt = check_dt(dt)
        pending, self._pending = self._pending, None
        if pending is None:
            return self.body.advance(dt)
        late = self.last_latency = float(self.latency()) if callable(self.latency) else float(self.latency)
        if not 0.0 <= late < dt:
            raise ValueError(f"a latency of {late} s is not within the step of {dt} s")
        if late > 0:
            self.body.advance(late)
        self.body.command(pending)
        return self.body.advance(dt - late)
