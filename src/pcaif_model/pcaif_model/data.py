"""UCI Character Trajectories: loading (both file layouts), the authors' preprocessing, splits.

Two layouts are read:

- the UCI download ``mixoutALL_shifted.mat``: ``mixout`` (1×2858 cell of (3, L) arrays) and the
  struct ``consts`` with ``charlabels`` (labels 1..20) and ``key`` (the letters);
- the labelled half that circulates in course material (``trajectories_train.mat``):
  ``xtrain`` (object array of (3, L)), ``ytrain`` (labels 1..20), ``key``.

Preprocessing (the notebook's): drop the all-zero padding columns, integrate the velocities with a
cumulative sum, resample to T steps by index ⌊t·L/T⌋, keep x and y, divide by 10.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pcaif_model.paths import repo_root
from pcaif_model.preprocessing import ALPHABET, DataError, Preprocessing, preprocess

__all__ = [
    "ALPHABET",
    "DataError",
    "Preprocessing",
    "preprocess",
    "DATA_ENV",
    "DATA_FILE",
    "UCI_URL",
    "CharacterDataset",
    "LetterSplit",
    "user_cache_file",
    "default_data_candidates",
    "resolve_data_path",
    "load_character_trajectories",
    "letter_split",
]

DATA_ENV = "PCAIF_DATA"
DATA_FILE = "mixoutALL_shifted.mat"
UCI_URL = "https://archive.ics.uci.edu/dataset/175/character+trajectories"
FETCH_HELP = (
    f"To download the UCI 'Character Trajectories' data set ({UCI_URL}) run: pcaif data fetch "
    f"(it goes to ${DATA_ENV} if set, else the user cache); or pass {DATA_FILE} with --data FILE "
    f"or set {DATA_ENV}=FILE."
)


@dataclass
class CharacterDataset:
    """Raw recordings (3, L) with their letters, in file order."""

    raw: list[np.ndarray]
    letters: np.ndarray  # (N,) str
    path: Path
    layout: str  # "uci" or "labelled"

    @property
    def alphabet(self) -> list[str]:
        return sorted(set(self.letters.tolist()))


@dataclass
class LetterSplit:
    """Preprocessed trajectories (N, T, 2) of the chosen letters; labels index ``letters``."""

    letters: tuple[str, ...]
    train: np.ndarray
    train_labels: np.ndarray
    test: np.ndarray
    test_labels: np.ndarray
    preprocessing: Preprocessing


def user_cache_file() -> Path:
    """Where ``pcaif data fetch`` puts the data set by default: $XDG_CACHE_HOME/pcaif (else ~/.cache/pcaif)."""
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg) if xdg and Path(xdg).is_absolute() else Path.home() / ".cache"
    return base / "pcaif" / DATA_FILE


def default_data_candidates() -> list[Path]:
    """Where the data set is looked for when neither --data nor $PCAIF_DATA is given: the project's
    data, the shared course data beside the clone or the working directory, then the user cache."""
    out = []
    root = repo_root()
    for base in ([root, root.parent / "shared"] if root else []) + [Path.cwd(), Path.cwd().parent / "shared"]:
        out.append(base / "data" / "character_trajectories" / "trajectories_train.mat")
        out.append(base / "data" / DATA_FILE)
    out += [user_cache_file(), Path.home() / ".cache" / "pcaif" / DATA_FILE]
    seen, unique = set(), []
    for p in out:
        if p not in seen:
            seen.add(p)
            unique.append(p)
    return unique


def resolve_data_path(path: str | os.PathLike[str] | None = None) -> Path:
    """The data file: ``path``, else $PCAIF_DATA, else the first default candidate that exists."""
    if path is not None:
        p = Path(path)
        if not p.is_file():
            raise DataError(f"data file not found: {p}. {FETCH_HELP}")
        return p
    env = os.environ.get(DATA_ENV)
    if env:
        p = Path(env)
        if not p.is_file():
            raise DataError(f"${DATA_ENV} names {p}, which does not exist. {FETCH_HELP}")
        return p
    candidates = default_data_candidates()
    for p in candidates:
        if p.is_file():
            return p
    looked = "\n  ".join(str(p) for p in candidates)
    raise DataError(f"no Character Trajectories file given and none found; looked in:\n  {looked}\n{FETCH_HELP}")


def _as_str(x: Any) -> str:
    while isinstance(x, np.ndarray):
        x = x.reshape(-1)[0] if x.size else ""
    return str(x)


def _cells(x: Any) -> list[np.ndarray]:
    arr = np.asarray(x, dtype=object).reshape(-1)
    return [np.asarray(a, dtype=np.float64) for a in arr]


def load_character_trajectories(path: str | os.PathLike[str] | None = None) -> CharacterDataset:
    """Read the data set (either layout); errors name the file and what is wrong with it."""
    import scipy.io  # lazy: scipy only for the .mat file layout

    p = resolve_data_path(path)
    try:
        mat = scipy.io.loadmat(p, squeeze_me=False, struct_as_record=True)
    except Exception as exc:  # scipy raises several types for corrupt files  # noqa: BLE001
        raise DataError(f"cannot read {p} as a MATLAB file ({type(exc).__name__}: {exc})") from None
    keys = sorted(k for k in mat if not k.startswith("__"))
    try:
        if "mixout" in mat and "consts" in mat:
            consts = mat["consts"].reshape(-1)[0]
            raw = _cells(mat["mixout"])
            labels = np.asarray(consts["charlabels"]).reshape(-1).astype(int)
            key = [_as_str(k) for k in np.asarray(consts["key"]).reshape(-1)]
            layout = "uci"
        elif "xtrain" in mat and "ytrain" in mat and "key" in mat:
            raw = _cells(mat["xtrain"])
            labels = np.asarray(mat["ytrain"]).reshape(-1).astype(int)
            key = [_as_str(k) for k in np.asarray(mat["key"], dtype=object).reshape(-1)]
            if len(key) == 1 and len(key[0]) > 1:  # a char array read as one string
                key = list(key[0])
            layout = "labelled"
        else:
            raise DataError(
                f"{p} is not a Character Trajectories file: expected keys 'mixout' and 'consts' "
                f"(UCI download) or 'xtrain', 'ytrain', 'key' (labelled half); found {keys}"
            )
    except DataError:
        raise
    except (KeyError, ValueError, IndexError, TypeError) as exc:
        raise DataError(f"{p}: unexpected layout inside keys {keys} ({type(exc).__name__}: {exc})") from None
    if len(raw) != len(labels):
        raise DataError(f"{p}: {len(raw)} trajectories but {len(labels)} labels")
    if labels.size and (labels.min() < 1 or labels.max() > len(key)):
        raise DataError(f"{p}: labels outside 1..{len(key)} (the key has {len(key)} letters)")
    for i, r in enumerate(raw):
        if r.ndim != 2 or r.shape[0] != 3:
            raise DataError(f"{p}: trajectory {i} has shape {r.shape}, expected (3, L)")
    letters = np.array([key[k - 1] for k in labels])
    return CharacterDataset(raw=raw, letters=letters, path=p, layout=layout)


def letter_split(
    dataset: CharacterDataset,
    letters: Sequence[str],
    n_train: int = 20,
    n_test: int = 20,
    seed: int | None = None,
    pre: Preprocessing = Preprocessing(),
) -> LetterSplit:
    """Per letter, ``n_train`` training and ``n_test`` test trajectories.

    ``seed=None`` takes the first samples in file order for training and the next for testing
    (the notebook's protocol); an integer shuffles each letter's samples with that seed first.
    """
    letters = tuple(letters)
    if not letters:
        raise ValueError("choose at least one letter")
    if len(set(letters)) != len(letters):
        raise ValueError(f"letters repeat: {letters}")
    unknown = [c for c in letters if c not in dataset.alphabet]
    if unknown:
        raise ValueError(f"letters {unknown} are not in the data set (it has {''.join(dataset.alphabet)})")
    if n_train < 1 or n_test < 0:
        raise ValueError(f"need n_train ≥ 1 and n_test ≥ 0, got {n_train}, {n_test}")
    rng = None if seed is None else np.random.default_rng(seed)
    parts: dict[str, list[Any]] = {"train": [], "train_labels": [], "test": [], "test_labels": []}
    for li, c in enumerate(letters):
        idx = np.flatnonzero(dataset.letters == c)
        if len(idx) < n_train + n_test:
            raise ValueError(f"letter {c!r} has {len(idx)} samples, fewer than {n_train} + {n_test}")
        if rng is not None:
            idx = rng.permutation(idx)
        for name, sel in (("train", idx[:n_train]), ("test", idx[n_train : n_train + n_test])):
            parts[name].extend(preprocess(dataset.raw[i], pre) for i in sel)
            parts[name + "_labels"].extend([li] * len(sel))
    steps = pre.steps
    return LetterSplit(
        letters=letters,
        train=np.asarray(parts["train"]).reshape(-1, steps, 2),
        train_labels=np.asarray(parts["train_labels"], dtype=int),
        test=np.asarray(parts["test"]).reshape(-1, steps, 2),
        test_labels=np.asarray(parts["test_labels"], dtype=int),
        preprocessing=pre,
    )
