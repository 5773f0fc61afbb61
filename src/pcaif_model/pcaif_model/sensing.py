"""Control through the measured pen: a pen sensor with noise and delay, and the sensory error
the controller computes from it instead of from the forward model alone.

The sensor (the plant's side, :class:`PenSensor`): the reading of step s is the pen after the
command uₛ plus noise, yₛ = f(uₛ) + σ·ξₛ, ξₛ ~ N(0, I₂) drawn from
``numpy.random.default_rng([seed, episode])`` (seeded as the perturbation is); it is delivered
``delay`` = k steps late: the controller has it at step s + 1 + k (k = 0: the pen of the command
just executed).

The sensory error (the controller's side, :class:`MeasuredError`), per ``source``:

- ``forward_model``: eₜ = f(m̃ₜ) − T(oᵛₜ), the paper's (no measurement);
- ``measured``: eₜ = yₛ − T(oᵛₜ) with s = t − 1 − k, the latest reading;
- ``measured`` with ``compensate``: eₜ = f(m̃ₜ) + (yₛ − f(uₛ)) − T(oᵛₜ), the forward model's
  prediction corrected by the error of its prediction for the step the reading belongs to
  (a Smith predictor).

Before the first reading (t ≤ k) the error is the forward model's. The gradient step is the
controller's, through the Jacobian of the forward model at m̃ₜ: :class:`SensedForwardModel` is
the forward model shifted by the measured offset, so :class:`ActiveInferenceController` runs
unchanged.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Any

import numpy as np

from pcaif_model.forward_model import ForwardModel
from pcaif_model.parameters import parameter
from pcaif_model.validation import check_array, check_finite_scalar

__all__ = ["SensorySource", "SensorConfig", "SensingConfig", "sensor_noise", "PenSensor", "SensedForwardModel",
           "MeasuredError", "SensoryChannel"]


class SensorySource(str, enum.Enum):
    FORWARD_MODEL = "forward_model"
    MEASURED = "measured"

    @classmethod
    def parse(cls, value: Any) -> SensorySource:
        try:
            return cls(value)
        except ValueError:
            raise ValueError(f"sensory_source must be one of {', '.join(k.value for k in cls)}, got {value!r}") from None


def _int(name: str, value: Any, lo: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < lo:
        raise ValueError(f"{name} must be an integer ≥ {lo}, got {value!r}")
    return int(value)


@dataclass(frozen=True)
class SensorConfig:
    """The pen sensor: sigma, the noise's standard deviation (canvas units); delay, k steps late;
    seed, with the episode index, of the noise."""

    sigma: float = parameter(0.0, "σ of the pen sensor's noise N(0, σ²·I) on arm/pen_measured (canvas units)",
                             lo=0.0, hi=100.0)
    delay: int = parameter(0, "k: arm/pen_measured carries the reading of step t − k, published at step t (the "
                           "controller's sensor_delay must be the same)", lo=0, hi=1000)
    seed: int = parameter(0, "seed of the sensor noise (with the episode index)", lo=0, hi=2**31 - 1)

    def __post_init__(self) -> None:
        sigma = check_finite_scalar("sensor sigma", self.sigma)
        if sigma < 0:
            raise ValueError(f"sensor sigma must be ≥ 0, got {sigma}")
        object.__setattr__(self, "sigma", sigma)
        object.__setattr__(self, "delay", _int("sensor delay", self.delay, 0))
        object.__setattr__(self, "seed", _int("sensor seed", self.seed, 0))


@dataclass(frozen=True)
class SensingConfig:
    """The controller's sensory error: source (forward_model | measured); compensate, the delay
    compensation through the forward model (measured only); delay, the sensor's k as the
    controller knows it (which step a reading belongs to)."""

    source: SensorySource = parameter(SensorySource.FORWARD_MODEL, "the sensory error: 'forward_model', f(m̃) − "
                                      "T(oᵛ) (the paper's); 'measured', the latest reading of arm/pen_measured in "
                                      "place of f(m̃)")
    compensate: bool = parameter(False, "sensory_source measured: f(m̃ₜ) + (yₛ − f(uₛ)) in place of yₛ, the delay "
                                 "compensated through the forward model")
    delay: int = parameter(0, "k: the error of step t uses the reading of step t − 1 − k (the arm's sensor_delay)",
                           lo=0, hi=1000)

    def __post_init__(self) -> None:
        object.__setattr__(self, "source", SensorySource.parse(self.source))
        if not isinstance(self.compensate, (bool, np.bool_)):
            raise ValueError(f"compensate must be true or false, got {self.compensate!r}")
        if self.compensate and self.source is not SensorySource.MEASURED:
            raise ValueError("delay compensation needs sensory_source = measured")
        object.__setattr__(self, "delay", _int("sensor delay", self.delay, 0))


def sensor_noise(cfg: SensorConfig, episode: int, steps: int) -> np.ndarray:
    """(steps, 2) noise of one episode's readings."""
    if cfg.sigma == 0:
        return np.zeros((steps, 2))
    return np.random.default_rng([cfg.seed, int(episode)]).standard_normal((steps, 2)) * cfg.sigma


class PenSensor:
    """The plant's pen sensor: readings yₛ = penₛ + noiseₛ, delivered ``delay`` steps late."""

    def __init__(self, config: SensorConfig | None = None) -> None:
        self.config = SensorConfig() if config is None else config
        self._noise: np.ndarray | None = None

    def begin(self, episodes: list[int] | np.ndarray, steps: int) -> None:
        self._noise = np.stack([sensor_noise(self.config, int(e), steps) for e in episodes])

    def measure(self, t: int, pen: np.ndarray) -> np.ndarray:
        """The reading (B, 2) of step t's pen (delivered at step t + 1 + delay)."""
        if self._noise is None:
            raise RuntimeError("begin() an episode before measuring")
        reading: np.ndarray = check_array("pen", pen, (self._noise.shape[0], 2)) + self._noise[:, t]
        return reading


class SensedForwardModel:
    """The forward model shifted by an offset (B, 2): f(m) + offset, same Jacobian."""

    def __init__(self, model: ForwardModel) -> None:
        self.model = model
        self.offset: np.ndarray | None = None

    @property
    def n_joints(self) -> int:
        return self.model.n_joints

    def forward_and_jacobian(self, m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        pos, jac = self.model.forward_and_jacobian(m)
        return (pos if self.offset is None else pos + self.offset), jac


class MeasuredError:
    """The controller's side: keeps the commands sent and the readings received, and sets the
    offset of its :class:`SensedForwardModel` before each step."""

    def __init__(self, model: ForwardModel, config: SensingConfig | None = None) -> None:
        self.config = SensingConfig() if config is None else config
        self.sensed = SensedForwardModel(model)
        self._u: dict[int, np.ndarray] = {}
        self._y: dict[int, np.ndarray] = {}

    def begin(self) -> None:
        self._u.clear()
        self._y.clear()
        self.sensed.offset = None

    def reading_step(self, t: int) -> int:
        """s, the step whose reading the error of step t uses (< 0: none yet)."""
        return t - 1 - self.config.delay

    def before_step(self, t: int, m: np.ndarray) -> None:
        """Set the offset for step t's (disturbed) motor command m̃ₜ (B, J)."""
        s = self.reading_step(t)
        self.prepare(m, s if s >= 0 else None)

    def has_reading(self, key: int) -> bool:
        return key in self._y

    def prepare(self, m: np.ndarray, key: int | None) -> None:
        """Set the offset for the motor command m̃ (B, J) from the reading and the command stored
        under ``key`` (a step index in-process, a stamp in the graph; None: no reading yet)."""
        self.sensed.offset = None
        if self.config.source is not SensorySource.MEASURED or key is None:
            return
        if key not in self._y:
            raise ValueError(f"no pen reading of step {key} (the sensor's delay is {self.config.delay})")
        y = self._y.pop(key)
        base = self.sensed.model.forward_and_jacobian(self._u.pop(key) if self.config.compensate else m)[0]
        self.sensed.offset = y - base
        for store in (self._u, self._y):
            for old in [k for k in store if k < key]:
                del store[old]

    def sent(self, key: int, u: np.ndarray) -> None:
        """The command executed at step ``key``."""
        self._u[key] = np.array(u, dtype=np.float64)

    def received(self, key: int, y: np.ndarray) -> None:
        """The pen reading of step ``key``."""
        self._y[key] = check_array("pen reading", y, (None, 2))


class SensoryChannel:
    """The sensor and the controller's measured error together, as :class:`EpisodeRunner` runs
    them in-process (the graph splits them between arm_sim and aif_controller)."""

    def __init__(self, model: ForwardModel, sensing: SensingConfig | None = None,
                 sensor: SensorConfig | None = None) -> None:
        sensing = SensingConfig() if sensing is None else sensing
        sensor = SensorConfig() if sensor is None else sensor
        if sensing.delay != sensor.delay:
            raise ValueError(f"the controller's sensor delay {sensing.delay} differs from the sensor's {sensor.delay}")
        self.sensor = PenSensor(sensor)
        self.error = MeasuredError(model, sensing)

    @property
    def forward_model(self) -> SensedForwardModel:
        """What the controller uses as its forward model."""
        return self.error.sensed

    def begin(self, episodes: list[int] | np.ndarray, steps: int) -> None:
        self.sensor.begin(episodes, steps)
        self.error.begin()

    def before_step(self, t: int, m: np.ndarray) -> None:
        self.error.before_step(t, m)

    def after_step(self, t: int, u: np.ndarray, pen: np.ndarray) -> None:
        self.error.sent(t, u)
        self.error.received(t, self.sensor.measure(t, pen))
