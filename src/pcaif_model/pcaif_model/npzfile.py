"""What the project's model files share: an ``.npz`` of arrays plus a JSON ``meta`` entry, written
atomically (a temporary file beside the target, then ``os.replace``: a failed save leaves the old
file as it was) and read back with a clear error for each way the file can be wrong."""

from __future__ import annotations

import json
import os
import tempfile
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["FileFormat", "write_npz", "read_npz"]


def write_npz(path: str | os.PathLike[str], meta: Mapping[str, Any], arrays: Mapping[str, np.ndarray]) -> Path:
    """Write ``arrays`` and ``meta`` (as JSON) to ``path`` atomically."""
    path = Path(path)
    if "meta" in arrays:
        raise ValueError("'meta' is the metadata entry, not an array name")
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        entries: dict[str, Any] = {"meta": np.array(json.dumps(dict(meta))), **arrays}  # Any: savez has keyword parameters too
        with os.fdopen(fd, "wb") as fh:
            np.savez(fh, **entries)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


@dataclass(frozen=True)
class FileFormat:
    """What a pcaif .npz file of one kind says it is (its ``meta``'s magic and format version), and
    how the errors name it."""

    what: str  # "model", "forward model", ...
    magic: str
    version: int
    other_hint: str = ""  # after "… is not a pcaif <what> file": what it may be instead
    version_hint: str = ""  # after a version mismatch: what to do


def read_npz(path: str | os.PathLike[str], error: type[Exception], fmt: FileFormat) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """(arrays, meta) of the file at ``path``; ``error`` naming the problem when it is missing,
    unreadable, its metadata missing or corrupt, or it is not of ``fmt`` (magic, version)."""
    what = fmt.what
    path = Path(path)
    if not path.is_file():
        raise error(f"{what} file not found: {path}")
    if not zipfile.is_zipfile(path):  # numpy would try it as a .npy or a pickle and say so
        raise error(f"{path} is not a readable {what} file: not an .npz archive (another kind of file, or cut short)")
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise error(f"{path} is not a readable {what} file ({type(exc).__name__}: {exc})") from None
    if "meta" not in arrays:
        raise error(f"{path} has no 'meta' entry: not a pcaif {what} file (entries: {sorted(arrays)})")
    try:
        meta = json.loads(str(arrays.pop("meta")))
    except json.JSONDecodeError as exc:
        raise error(f"{path}: corrupt metadata ({exc})") from None
    if not isinstance(meta, dict):
        raise error(f"{path}: corrupt metadata (not a JSON object)")
    if meta.get("magic") != fmt.magic:
        raise error(f"{path} is not a pcaif {what} file" + (f" ({fmt.other_hint})" if fmt.other_hint else ""))
    if meta.get("format_version") != fmt.version:
        raise error(f"{path} has {what} format version {meta.get('format_version')}, this pcaif reads version "
                    f"{fmt.version}" + (f": {fmt.version_hint}" if fmt.version_hint else ""))
    return arrays, meta
