"""What every experiment shares: the run context (output folder, quick or full, models, data),
JSON results, figures, the error measure and the in-process architecture run.

Error measure (all experiments, as the paper's captions): the mean distance between a produced
trajectory and the test trajectories of the same letter, mean_t ‖yₜ − T(o_testₜ)‖, averaged over
the test trajectories of the letter, over the produced trajectories of that letter, then over
the letters; T is the scaling / rotation of the experiment (identity otherwise).

Gains: the visual→motor control gains (α_m, α_hᵐ) used by the perturbation, intermittent,
scaling and rotation experiments, and the motor→visual gain α_hᵛ of the impairment experiment,
are chosen once per pair of models on the *training* letters (:func:`control_gains`,
:func:`correction_gain`), written into every result, and never looked at on test letters.
"""

from __future__ import annotations

import subprocess
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Optional, Sequence, TypeVar, cast

import numpy as np

from pcaif_core.arm import Arm, ArmConfig
from pcaif_core.controller import NOTEBOOK_ALPHA_M, ActiveInferenceController, visual_transform
from pcaif_core.data import CharacterDataset, LetterSplit, letter_split, load_character_trajectories
from pcaif_core.episode import ArmSimulator, EpisodeRunner, PCRNNUnit, PerturbationConfig, Trace
from pcaif_core.jsonio import write_json
from pcaif_core.models import ModelFile, load_model
from pcaif_core.pcrnn import PCRNN
from pcaif_core.settings import EpisodeBatchRunner, EpisodeSettings
from pcaif_core.training import MotorTrainingConfig, VisualTrainingConfig, train_motor, train_visual

__all__ = [
    "DEFAULT_VISUAL",
    "DEFAULT_MOTOR",
    "Context",
    "impair",
    "mean_distance",
    "run_architecture",
    "InProcessRunner",
    "control_gains",
    "correction_gain",
    "free_causes_run",
    "figure",
    "save_figure",
]


def _repo_root() -> Path:
    here = Path(__file__).resolve()
    for parent in here.parents:
        if (parent / "src").is_dir() and (parent / "scripts").is_dir():
            return parent
    return Path.cwd()


REPO = _repo_root()
DEFAULT_VISUAL = REPO / "models" / "visual_abc.npz"
DEFAULT_MOTOR = REPO / "models" / "motor_abc.npz"
ALPHABET_VISUAL_FILE = REPO / "models" / "visual_all.npz"  # the shipped 20-letter models
ALPHABET_MOTOR_FILE = REPO / "models" / "motor_all.npz"

# the quick models: small, trained in seconds, so CI needs no model file
# the experiments train in float64: their documented numbers were made so (float32 is faster and
# as good, but motor training amplifies the last digits of the visual model it learns from)
QUICK_VISUAL = VisualTrainingConfig(iterations=1000, n_hidden=100, halve_every=500, seed=0, precision="float64")
FULL_VISUAL = VisualTrainingConfig(precision="float64")
QUICK_MOTOR = MotorTrainingConfig(iterations=2500, n_hidden=50, seed=0, eval_every=2500)

_CACHE: dict[Any, Any] = {}
_T = TypeVar("_T")
_Models = tuple[ModelFile, ModelFile, dict[str, Any]]  # (visual, motor, provenance)


# -- the architecture, in-process ---------------------------------------------------------------
def run_architecture(visual: PCRNN, motor: PCRNN, arm: Arm, labels: np.ndarray, settings: EpisodeSettings,
                     episodes: Optional[Sequence[int]] = None) -> Trace:
    """One batch of episodes through :class:`EpisodeRunner` (the step protocol of the nodes).

    alpha_m = alpha_h_m = 0 is the uncontrolled motor RNN (free run, disturbance still added to
    its output); alpha_h_v = 0 is the free-running visual RNN."""
    labels = np.asarray(labels, dtype=int)
    runner = EpisodeRunner(
        visual=PCRNNUnit(visual, alpha_h=settings.alpha_h_v),
        motor=PCRNNUnit(motor, alpha_h=settings.alpha_h_m),
        controller=ActiveInferenceController(arm, settings.controller_config()),
        plant=ArmSimulator(arm, settings.perturbation),
    )
    return runner.run(visual.one_hot(labels), motor.one_hot(labels), settings.steps,
                      episodes=list(episodes) if episodes is not None else None)


class InProcessRunner:
    """The :class:`~pcaif_core.settings.EpisodeBatchRunner` of this process: :func:`run_architecture`."""

    def run(self, visual: PCRNN, motor: PCRNN, arm: Arm, labels: np.ndarray, settings: EpisodeSettings,
            episodes: Optional[Sequence[int]] = None) -> Trace:
        return run_architecture(visual, motor, arm, labels, settings, episodes)


@dataclass
class Context:
    """One experiment run. ``quick`` and full share every code path; only sizes differ
    (:meth:`size`). ``visual``/``motor`` are model files (full runs default to the shipped
    models/visual_abc.npz and models/motor_abc.npz; quick runs without them train small ones)."""

    out: Path
    quick: bool = False
    visual: Optional[str] = None
    motor: Optional[str] = None
    seeds: Optional[int] = None
    data: Optional[str] = None
    progress: bool = False
    letter_counts: Optional[Sequence[int]] = None  # capacity: the letter counts to run (default: its grid)
    log: Callable[[str], None] = field(default=lambda s: print(s, file=sys.stderr, flush=True))
    # what runs the evaluation episodes of the perturbation and impairment experiments: in-process
    # by default; pcaif_graph.experiment gives the node graph and a bag replay
    runner: EpisodeBatchRunner = field(default_factory=InProcessRunner)

    def __post_init__(self) -> None:
        self.out = Path(self.out)

    def run(self, visual: PCRNN, motor: PCRNN, arm: Arm, labels: np.ndarray, settings: EpisodeSettings,
            episodes: Optional[Sequence[int]] = None) -> Trace:
        """One batch of episodes through ``self.runner`` (in-process, the node graph, a recorded bag)."""
        return self.runner.run(visual, motor, arm, labels, settings, episodes)

    def size(self, quick: _T, full: _T) -> _T:
        return quick if self.quick else full

    def n_seeds(self, quick: int, full: int) -> int:
        return int(self.seeds) if self.seeds else self.size(quick, full)

    # -- data ---------------------------------------------------------------------------------
    def dataset(self) -> CharacterDataset:
        key = ("dataset", self.data)
        if key not in _CACHE:
            _CACHE[key] = load_character_trajectories(self.data)
        return cast(CharacterDataset, _CACHE[key])

    def split(self, letters: Sequence[str]) -> LetterSplit:
        key = ("split", self.data, tuple(letters))
        if key not in _CACHE:
            _CACHE[key] = letter_split(self.dataset(), tuple(letters))
        return cast(LetterSplit, _CACHE[key])

    # -- models -------------------------------------------------------------------------------
    def models(self) -> tuple[ModelFile, ModelFile, dict[str, Any]]:
        """(visual, motor, provenance) for the three letters a, b, c."""
        key = ("models", self.quick, self.visual, self.motor, self.data)
        if key in _CACHE:
            return cast(_Models, _CACHE[key])
        if self.visual or self.motor or not self.quick:
            vpath = Path(self.visual) if self.visual else DEFAULT_VISUAL
            mpath = Path(self.motor) if self.motor else DEFAULT_MOTOR
            for p, what in ((vpath, "visual"), (mpath, "motor")):
                if not p.is_file():
                    raise FileNotFoundError(
                        f"{what} model {p} not found: pass --{what} FILE, or train one with "
                        f"`pcaif train-{what}`, or use --quick (trains small models itself)")
            visual, motor = load_model(vpath, kind="visual"), load_model(mpath, kind="motor")
            prov = {"visual": str(vpath), "motor": str(mpath), "trained_here": False}
        else:
            visual, motor, prov = self.quick_models(("a", "b", "c"))
        if motor.letters != visual.letters:
            raise ValueError(f"visual letters {visual.letters} differ from motor letters {motor.letters}")
        prov.update({"letters": list(visual.letters), "visual_config": visual.model.config.to_dict(),
                     "motor_config": motor.model.config.to_dict()})
        _CACHE[key] = (visual, motor, prov)
        return cast(_Models, _CACHE[key])

    def quick_models(self, letters: Sequence[str]) -> tuple[ModelFile, ModelFile, dict[str, Any]]:
        key = ("quick_models", self.data, tuple(letters))
        if key not in _CACHE:
            split = self.split(letters)
            t0 = time.perf_counter()
            visual, vm = train_visual(split, QUICK_VISUAL, progress=False)
            motor, mm = train_motor(visual, split, QUICK_MOTOR, progress=False)
            prov = {"visual": "trained here", "motor": "trained here", "trained_here": True,
                    "visual_training": asdict(QUICK_VISUAL), "motor_training": asdict(QUICK_MOTOR),
                    "visual_final_mse": vm["final_mse"], "motor_test_distance": mm["test_distance"],
                    "training_seconds": time.perf_counter() - t0}
            _CACHE[key] = (visual, motor, prov)
        return cast(_Models, _CACHE[key])

    def arm(self, motor: ModelFile) -> Arm:
        return Arm(motor.arm or ArmConfig())

    # -- output -------------------------------------------------------------------------------
    def path(self, name: str) -> Path:
        self.out.mkdir(parents=True, exist_ok=True)
        return self.out / name

    def write_result(self, name: str, payload: dict[str, Any], started: float) -> Path:
        payload = dict(payload)
        payload.setdefault("experiment", name)
        payload["quick"] = self.quick
        payload["wall_seconds"] = time.perf_counter() - started
        payload["command"] = " ".join(["pcaif"] + sys.argv[1:]) if Path(sys.argv[0]).name == "pcaif" else None
        payload["git"] = _git_head()
        path = self.path(f"{name}.json")
        write_json(path, payload)
        return path


def _git_head() -> Optional[str]:
    try:
        out = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"], capture_output=True,
                             text=True, timeout=5)
        return out.stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        return None


# -- figures ----------------------------------------------------------------------------------
def figure(ncols: int, nrows: int = 1, size: float = 2.8, aspect: float = 1.0) -> tuple[Any, Any]:
    import matplotlib  # lazy: matplotlib only when a figure is drawn

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # lazy: matplotlib only when a figure is drawn

    fig, axes = plt.subplots(nrows, ncols, figsize=(size * ncols, size * aspect * nrows), squeeze=False)
    return fig, axes


def save_figure(fig: Any, path: Path, dpi: int = 90) -> str:
    import matplotlib.pyplot as plt  # lazy: matplotlib only when a figure is drawn

    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path.name


# -- errors -----------------------------------------------------------------------------------
def mean_distance(produced: np.ndarray, labels: np.ndarray, split: LetterSplit, scale: float = 1.0,
                  rotation: float = 0.0, which: str = "test") -> dict[str, Any]:
    """Mean distance of ``produced`` (B, T, 2) to the ``which`` trajectories of the same letter,
    transformed by (scale, rotation) about the start (0, 0). Returns the mean over letters and
    the per-letter means."""
    refs = split.test if which == "test" else split.train
    ref_labels = split.test_labels if which == "test" else split.train_labels
    refs = visual_transform(refs.reshape(-1, 2), scale, rotation).reshape(refs.shape)
    per = {}
    for i, c in enumerate(split.letters):
        rows = produced[labels == i]
        if not rows.size:
            continue
        r = refs[ref_labels == i]
        d = np.linalg.norm(rows[:, None] - r[None], axis=-1).mean()
        per[c] = float(d)
    return {"mean": float(np.mean(list(per.values()))), "per_letter": per}


def free_causes_run(model: PCRNN, causes: np.ndarray, steps: int) -> np.ndarray:
    """Free-running prediction (B, T, k) of a PC-RNN from given causes (B, p)."""
    unit = PCRNNUnit(model)
    unit.reset(causes)
    out = []
    for _ in range(steps):
        out.append(unit.predict())
        unit.correct(None)
    return np.stack(out, axis=1)


ALPHA_M_GRID = (1 / 240, 1 / 120, 1 / 90, 1 / 60, 1 / 45, 1 / 30, NOTEBOOK_ALPHA_M)
ALPHA_H_M_GRID = (0.0, 1e-3, 1e-2, 3e-2, 1e-1)
TUNING_SIGMA2 = (0.2, 0.6, 1.0)
TUNING_SEED = 10_000  # perturbation seed of the gain selection: never the evaluation seeds


def control_gains(ctx: Context) -> dict[str, Any]:
    """(α_m, α_hᵐ) minimising the mean distance of the controlled, perturbed drawing to the
    *training* letters, averaged over σ² ∈ {0.2, 0.6, 1.0}; noise seeds disjoint from the
    evaluation's. Returns the choice and the whole grid."""
    visual, motor, _ = ctx.models()
    key = ("gains", id(visual), id(motor), ctx.quick)
    if key in _CACHE:
        return cast(dict[str, Any], _CACHE[key])
    split = ctx.split(visual.letters)
    arm = ctx.arm(motor)
    p = len(visual.letters)
    reps = ctx.size(4, 10)
    labels = np.repeat(np.arange(p), reps)
    grid = []
    for am in ALPHA_M_GRID:
        for ah in ALPHA_H_M_GRID:
            errs = []
            for s2 in TUNING_SIGMA2:
                settings = EpisodeSettings(am, ah, perturbation=PerturbationConfig(sigma2=s2, t0=10, seed=TUNING_SEED))
                tr = run_architecture(visual.model, motor.model, arm, labels, settings)
                pen = tr["pen"]
                errs.append(mean_distance(pen, labels, split, which="train")["mean"] if np.isfinite(pen).all()
                            else float("inf"))
            grid.append({"alpha_m": am, "alpha_h_m": ah, "train_error": float(np.mean(errs))})
    best = min(grid, key=lambda g: g["train_error"])
    res = {"alpha_m": best["alpha_m"], "alpha_h_m": best["alpha_h_m"], "train_error": best["train_error"],
           "criterion": "mean distance to the training letters, controlled and perturbed (sigma2 in "
                        f"{list(TUNING_SIGMA2)}, t>10, noise seed {TUNING_SEED}), {reps} episodes per letter",
           "grid": grid}
    _CACHE[key] = res
    return res


ALPHA_H_V_GRID = (1e-2, 3e-2, 1e-1, 3e-1, 1.0, 3.0)
TUNING_SIGMA_I2 = (0.04, 0.1)


def impair(model: PCRNN, sigma2: float, rng: np.random.Generator) -> PCRNN:
    """A copy with W_out, W_p, W_f, W_c multiplied entry-wise by N(1, σᵢ²) noise."""
    w = model.weights.copy()
    for name in ("w_out", "w_p", "w_f", "w_c"):
        arr = getattr(w, name)
        setattr(w, name, arr * (1.0 + np.sqrt(sigma2) * rng.standard_normal(arr.shape)))
    return PCRNN(model.config, w)


def correction_gain(ctx: Context) -> dict[str, Any]:
    """α_hᵛ of the motor→visual correction, chosen on the training letters: mean distance of the
    corrected visual prediction to the training letters, σᵢ² ∈ {0.04, 0.1}, impairment seeds
    disjoint from the evaluation's."""
    visual, motor, _ = ctx.models()
    key = ("vgain", id(visual), id(motor), ctx.quick)
    if key in _CACHE:
        return cast(dict[str, Any], _CACHE[key])
    split = ctx.split(visual.letters)
    arm = ctx.arm(motor)
    p = len(visual.letters)
    labels = np.arange(p)
    reps = ctx.size(3, 8)
    impaired = [impair(visual.model, s2, np.random.default_rng([TUNING_SEED, k, int(s2 * 1000)]))
                for s2 in TUNING_SIGMA_I2 for k in range(reps)]
    grid = []
    for ah in ALPHA_H_V_GRID:
        errs = []
        for vm in impaired:
            tr = run_architecture(vm, motor.model, arm, labels, EpisodeSettings(alpha_h_v=ah))
            ov = tr["o_v"]
            errs.append(mean_distance(ov, labels, split, which="train")["mean"] if np.isfinite(ov).all() else float("inf"))
        grid.append({"alpha_h_v": ah, "train_error": float(np.mean(errs))})
    best = min(grid, key=lambda g: g["train_error"])
    res = {"alpha_h_v": best["alpha_h_v"], "train_error": best["train_error"],
           "criterion": f"mean distance of the corrected visual prediction to the training letters, sigma_i2 in "
                        f"{list(TUNING_SIGMA_I2)}, {reps} impaired models each (seed {TUNING_SEED})",
           "grid": grid}
    _CACHE[key] = res
    return res
