"""A folder of trained quick models, shared by processes: the first process to need a pair trains
and saves it, the others (after waiting for it, not training beside it) read it back. A pair is
keyed by what made it: the data file (path, size, modification time), the letters, the training
recipes and the commit, so that a change to any of them trains a new pair (uncommitted changes to
the training code are not seen: clear the folder after such a change). The files are model files
(:mod:`pcaif_model.models`, float64 kept exactly), written atomically; a corrupt entry is trained
again rather than used.

``pcaif experiment NAME --quick --model-cache DIR`` uses one; the test suite gives its workers one
folder, so that the quick models are trained once per run rather than once per test file."""

from __future__ import annotations

import fcntl
import hashlib
import json
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from pcaif_model.jsonio import write_json
from pcaif_model.models import ModelFile, ModelFileError, load_model, save_model

__all__ = ["ModelCache", "ModelPair"]

ModelPair = tuple[ModelFile, ModelFile, dict[str, Any]]  # (visual, motor, provenance)


class ModelCache:
    """Model pairs in ``folder``, keyed by a JSON-able description of what made them."""

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)

    @staticmethod
    def digest(key: dict[str, Any]) -> str:
        return hashlib.sha256(json.dumps(key, sort_keys=True, default=str).encode()).hexdigest()[:20]

    def get_or_make(self, key: dict[str, Any], make: Callable[[], ModelPair]) -> ModelPair:
        """The pair for ``key``: read back when a process made it already, else ``make()``
        (under the folder's lock for this key, so that one process trains it) and saved."""
        stem = self.folder / f"quick_{self.digest(key)}"
        vpath, mpath, ppath = (stem.with_name(stem.name + s) for s in ("_visual.npz", "_motor.npz", "_provenance.json"))
        with self._locked(stem.with_name(stem.name + ".lock")):
            if ppath.is_file():  # written last: the two models are complete
                try:
                    entry = json.loads(ppath.read_text())
                    if entry["key"] == json.loads(json.dumps(key, default=str)):
                        return load_model(vpath, kind="visual"), load_model(mpath, kind="motor"), entry["provenance"]
                except (ModelFileError, OSError, ValueError, KeyError, TypeError):
                    ppath.unlink(missing_ok=True)  # corrupt or half-removed: train it again
            visual, motor, prov = make()
            save_model(vpath, visual)
            save_model(mpath, motor)
            write_json(ppath, {"key": key, "provenance": prov})
            return visual, motor, prov

    @contextmanager
    def _locked(self, path: Path) -> Iterator[None]:
        self.folder.mkdir(parents=True, exist_ok=True)
        with open(path, "w") as fh:
            fcntl.flock(fh, fcntl.LOCK_EX)  # released when the file closes, also when the process dies
            try:
                yield
            finally:
                fcntl.flock(fh, fcntl.LOCK_UN)
