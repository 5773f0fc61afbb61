"""Model files: one ``.npz`` holding a PC-RNN's weights, its config, the letters its causes stand
for, the data preprocessing, the arm (motor models), how a visual model recognises letters
(:class:`pcaif_model.recognition_calibration.RecognitionCalibration`, optional) and a format version.

Writes are atomic (a temporary file renamed into place), so an interrupted save never leaves a
half-written model behind.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pcaif_model.arm import ArmConfig
from pcaif_model.npzfile import FileFormat, read_npz, write_npz
from pcaif_model.pcrnn import PCRNN
from pcaif_model.pcrnn_parameters import PCRNNConfig, PCRNNWeights
from pcaif_model.preprocessing import Preprocessing
from pcaif_model.recognition_calibration import RecognitionCalibration
from pcaif_model.style import StyleCauses

__all__ = ["FORMAT_VERSION", "ModelFile", "ModelFileError", "save_model", "load_model", "calibration_of"]

FORMAT_VERSION = 1
MAGIC = "pcaif-model"
FORMAT = FileFormat("model", MAGIC, FORMAT_VERSION, version_hint="retrain it or use the pcaif that wrote it")


class ModelFileError(ValueError):
    """A model file is missing, corrupt, of another format version or inconsistent."""


@dataclass
class ModelFile:
    """A PC-RNN with what is needed to use it: kind ("visual" or "motor"), letters, preprocessing."""

    model: PCRNN
    kind: str
    letters: tuple[str, ...]
    preprocessing: Preprocessing = field(default_factory=Preprocessing)
    arm: ArmConfig | None = None
    info: dict[str, Any] = field(default_factory=dict[str, Any])  # training metadata (command, seed, metrics)
    recognition: RecognitionCalibration | None = None  # visual models: how they recognise letters
    style: StyleCauses | None = None  # visual models trained with style causes: one per training trajectory

    def label(self, letter: str) -> int:
        """Index of ``letter`` among the model's causes."""
        try:
            return self.letters.index(letter)
        except ValueError:
            raise ValueError(f"letter {letter!r} is not one of this {self.kind} model's {''.join(self.letters)}") from None


def save_model(path: str | os.PathLike[str], mf: ModelFile) -> Path:
    path = Path(path)
    if mf.kind not in ("visual", "motor"):
        raise ValueError(f"model kind must be 'visual' or 'motor', got {mf.kind!r}")
    if len(mf.letters) != mf.model.config.n_causes:
        raise ValueError(f"{len(mf.letters)} letters for {mf.model.config.n_causes} hidden causes")
    meta = {
        "magic": MAGIC,
        "format_version": FORMAT_VERSION,
        "kind": mf.kind,
        "letters": list(mf.letters),
        "config": mf.model.config.to_dict(),
        "preprocessing": mf.preprocessing.to_dict(),
        "arm": mf.arm.to_dict() if mf.arm else None,
        "info": mf.info,
        "recognition": mf.recognition.to_meta() if mf.recognition else None,
        "style": mf.style is not None,
    }
    arrays: dict[str, Any] = mf.model.weights.as_dict()  # np.savez(**arrays): Any, savez has keyword parameters too
    if mf.recognition is not None:
        mf.recognition.check(mf.model)
        arrays["recognition_variance"] = mf.recognition.variance
    if mf.style is not None:
        if mf.style.causes.shape[1] != mf.model.config.n_causes:
            raise ValueError(f"style causes have {mf.style.causes.shape[1]} entries, the model {mf.model.config.n_causes} causes")
        arrays["style_causes"], arrays["style_labels"] = mf.style.causes, mf.style.labels
    return write_npz(path, meta, arrays)


def load_model(path: str | os.PathLike[str], kind: str | None = None) -> ModelFile:
    """Read a model file; ``kind`` checks it is a visual or a motor model."""
    path = Path(path)
    arrays, meta = read_npz(path, ModelFileError, FORMAT)
    if kind is not None and meta.get("kind") != kind:
        raise ModelFileError(f"{path} holds a {meta.get('kind')} model, expected a {kind} model")
    try:
        config = PCRNNConfig(**meta["config"])
        missing = [n for n in PCRNNWeights.NAMES if n not in arrays]
        if missing:
            raise ModelFileError(f"{path} lacks weights {missing}")
        weights = PCRNNWeights(**{n: np.array(arrays[n], dtype=np.float64) for n in PCRNNWeights.NAMES})
        model = PCRNN(config, weights)
        pre = Preprocessing(**meta["preprocessing"])
        arm_meta: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in meta["arm"].items()} if meta.get("arm") else {}
        arm = ArmConfig(**arm_meta) if meta.get("arm") else None
        letters = tuple(meta["letters"])
        recognition = None
        if meta.get("recognition"):
            if "recognition_variance" not in arrays:
                raise ModelFileError(f"{path} has recognition settings but no 'recognition_variance'")
            rec = meta["recognition"]
            recognition = RecognitionCalibration(alpha_h=rec["alpha_h"], temperature=rec["temperature"],
                                                 variance=arrays["recognition_variance"], info=rec.get("info", {}))
            recognition.check(model)
        style = None
        if meta.get("style"):
            if "style_causes" not in arrays or "style_labels" not in arrays:
                raise ModelFileError(f"{path} says it has style causes but lacks 'style_causes' or 'style_labels'")
            style = StyleCauses(causes=np.array(arrays["style_causes"], dtype=np.float64), labels=arrays["style_labels"])
            if style.causes.shape[1] != config.n_causes:
                raise ModelFileError(f"{path}: style causes of {style.causes.shape[1]} entries for {config.n_causes} causes")
    except ModelFileError:
        raise
    except (KeyError, TypeError, ValueError) as exc:
        raise ModelFileError(f"{path}: inconsistent model file: {exc}") from None
    if len(letters) != config.n_causes:
        raise ModelFileError(f"{path}: {len(letters)} letters for {config.n_causes} hidden causes")
    return ModelFile(model=model, kind=meta["kind"], letters=letters, preprocessing=pre, arm=arm, info=meta.get("info", {}),
                     recognition=recognition, style=style)


def calibration_of(mf: ModelFile) -> RecognitionCalibration:
    """The model's recognition calibration; unit precision (a warning in the result) without one."""
    if mf.recognition is not None:
        return mf.recognition
    return RecognitionCalibration.unit(mf.model.config.n_causes, mf.preprocessing.steps, mf.model.config.n_out)
