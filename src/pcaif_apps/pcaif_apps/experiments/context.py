"""The run context every experiment takes: output folder, quick or full, the models and the data
(loaded or trained once, :mod:`~pcaif_apps.experiments.cache`), what runs its episodes, where its
independent runs execute (:mod:`~pcaif_apps.experiments.sweep`), and its JSON result."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, TypeVar, cast

import numpy as np

from pcaif_apps.experiments.cache import CACHE
from pcaif_apps.experiments.model_cache import ModelCache
from pcaif_apps.experiments.paths import DEFAULT_MOTOR, DEFAULT_VISUAL, git_head
from pcaif_apps.experiments.runner import InProcessRunner
from pcaif_apps.experiments.sweep import Run, SweepSpec, run_sweep
from pcaif_apps.training import (
    MotorTrainingConfig,
    VisualTrainingConfig,
    train_motor,
    train_visual,
)
from pcaif_model.arm import Arm, ArmConfig
from pcaif_model.data import (
    CharacterDataset,
    LetterSplit,
    letter_split,
    load_character_trajectories,
    resolve_data_path,
)
from pcaif_model.episode import Trace
from pcaif_model.jsonio import write_json
from pcaif_model.models import ModelFile, load_model
from pcaif_model.pcrnn import PCRNN
from pcaif_model.settings import EpisodeBatchRunner, EpisodeSettings

__all__ = ["Context", "QUICK_VISUAL", "FULL_VISUAL", "QUICK_MOTOR"]

# the quick models: small, trained in seconds, so CI needs no model file
# the experiments train in float64: their documented numbers were made so (float32 is faster and
# as good, but motor training amplifies the last digits of the visual model it learns from)
QUICK_VISUAL = VisualTrainingConfig(iterations=1000, n_hidden=100, halve_every=500, seed=0, precision="float64")
FULL_VISUAL = VisualTrainingConfig(precision="float64")
QUICK_MOTOR = MotorTrainingConfig(iterations=2500, n_hidden=50, seed=0, eval_every=2500)

@dataclass(frozen=True)
class Setup:
    """What an experiment on the models of :meth:`Context.models` starts from: the models and
    where they came from, the split of their letters, the motor model's arm, and when it started
    (the result's ``wall_seconds``, :meth:`Context.write_result`)."""

    visual: ModelFile
    motor: ModelFile
    provenance: dict[str, Any]
    split: LetterSplit
    arm: Arm
    started: float

    def labels(self, reps: int = 1) -> np.ndarray:
        """Each letter's index ``reps`` times in a row (one episode per entry)."""
        return np.repeat(np.arange(len(self.visual.letters)), reps)


_T = TypeVar("_T")
_R = TypeVar("_R")
_Models = tuple[ModelFile, ModelFile, dict[str, Any]]  # (visual, motor, provenance)


@dataclass
class Context:
    """One experiment run. ``quick`` and full share every code path; only sizes differ
    (:meth:`size`). ``visual``/``motor`` are model files (full runs default to the shipped
    models/visual_abc.npz and models/motor_abc.npz; quick runs without them train small ones)."""

    out: Path
    quick: bool = False
    visual: str | None = None
    motor: str | None = None
    seeds: int | None = None
    data: str | None = None
    progress: bool = False
    letter_counts: Sequence[int] | None = None  # capacity: the letter counts to run (default: its grid)
    model_cache: str | None = None  # a folder where the quick models are kept for other runs (model_cache.py)
    log: Callable[[str], None] = field(default=lambda s: print(s, file=sys.stderr, flush=True))
    # what runs the evaluation episodes of the perturbation and impairment experiments: in-process
    # by default; pcaif_graph.experiment gives the node graph and a bag replay
    runner: EpisodeBatchRunner = field(default_factory=InProcessRunner)
    # where the independent runs of a sweep execute: this process, local processes, a Dask cluster
    sweep: SweepSpec = field(default_factory=SweepSpec)

    def __post_init__(self) -> None:
        self.out = Path(self.out)

    def run(self, visual: PCRNN, motor: PCRNN, arm: Arm, labels: np.ndarray, settings: EpisodeSettings,
            episodes: Sequence[int] | None = None) -> Trace:
        """One batch of episodes through ``self.runner`` (in-process, the node graph, a recorded bag)."""
        return self.runner.run(visual, motor, arm, labels, settings, episodes)

    def map(self, desc: str, runs: Sequence[Run[_R]], on_result: Callable[[int, _R], None] | None = None,
            episodes: bool = False) -> list[_R]:
        """The results of ``runs`` (in their order) through ``self.sweep``'s executor; a tqdm bar
        counts the runs done (with ``progress``, or when stderr is a terminal). ``episodes``: the
        runs call ``self.runner``; they leave this process only when it is the plain in-process
        runner (the node graph and a bag replay run their episodes in order, here)."""
        spec = self.sweep if not episodes or type(self.runner) is InProcessRunner else SweepSpec()
        return run_sweep(spec, runs, desc=desc, progress=True if self.progress else None, on_result=on_result)

    def size(self, quick: _T, full: _T) -> _T:
        return quick if self.quick else full

    def n_seeds(self, quick: int, full: int) -> int:
        return int(self.seeds) if self.seeds else self.size(quick, full)

    # -- data ---------------------------------------------------------------------------------
    def dataset(self) -> CharacterDataset:
        key = ("dataset", self.data)
        if key not in CACHE:
            CACHE[key] = load_character_trajectories(self.data)
        return cast(CharacterDataset, CACHE[key])

    def split(self, letters: Sequence[str], seed: int | None = None) -> LetterSplit:
        """The letters' train/test split: the file order, or shuffled by ``seed``."""
        key = ("split", self.data, tuple(letters), seed)
        if key not in CACHE:
            CACHE[key] = letter_split(self.dataset(), tuple(letters), seed=seed)
        return cast(LetterSplit, CACHE[key])

    # -- models -------------------------------------------------------------------------------
    def models(self) -> tuple[ModelFile, ModelFile, dict[str, Any]]:
        """(visual, motor, provenance) for the three letters a, b, c."""
        key = ("models", self.quick, self.visual, self.motor, self.data)
        if key in CACHE:
            return cast(_Models, CACHE[key])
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
        CACHE[key] = (visual, motor, prov)
        return cast(_Models, CACHE[key])

    def quick_models(self, letters: Sequence[str]) -> tuple[ModelFile, ModelFile, dict[str, Any]]:
        key = ("quick_models", self.data, tuple(letters))
        if key not in CACHE:
            CACHE[key] = self._train_quick(letters) if self.model_cache is None else ModelCache(self.model_cache).get_or_make(
                self._quick_key(letters), lambda: self._train_quick(letters))
        return cast(_Models, CACHE[key])

    def _train_quick(self, letters: Sequence[str]) -> _Models:
        split = self.split(letters)
        t0 = time.perf_counter()
        visual, vm = train_visual(split, QUICK_VISUAL, progress=False)
        motor, mm = train_motor(visual, split, QUICK_MOTOR, progress=False)
        return visual, motor, {
            "visual": "trained here", "motor": "trained here", "trained_here": True,
            "visual_training": asdict(QUICK_VISUAL), "motor_training": asdict(QUICK_MOTOR),
            "visual_final_mse": vm["final_mse"], "motor_test_distance": mm["test_distance"],
            "training_seconds": time.perf_counter() - t0}

    def _quick_key(self, letters: Sequence[str]) -> dict[str, Any]:
        """What the quick models of ``letters`` are made from (the model cache's key)."""
        data = resolve_data_path(self.data).resolve()
        st = data.stat()
        return {"data": str(data), "data_size": st.st_size, "data_mtime_ns": st.st_mtime_ns, "letters": list(letters),
                "visual_training": asdict(QUICK_VISUAL), "motor_training": asdict(QUICK_MOTOR), "git": git_head()}

    def arm(self, motor: ModelFile) -> Arm:
        return Arm(motor.arm or ArmConfig())

    def setup(self) -> Setup:
        """The prologue every experiment on the a, b, c models shares: models, split, arm, clock."""
        started = time.perf_counter()
        visual, motor, prov = self.models()
        return Setup(visual, motor, prov, self.split(visual.letters), self.arm(motor), started)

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
        payload["git"] = git_head()
        path = self.path(f"{name}.json")
        write_json(path, payload)
        return path
