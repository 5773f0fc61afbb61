"""Continuing a letter in the style it was begun: a visual model with style causes
(:mod:`pcaif_model.style`) sees the first steps of a letter online, infers its causes within the
letter it is told (or within each letter hypothesis, keeping the one of the lowest free energy),
and runs free for the rest of the letter.

Bad input is refused before anything runs: a model file without style causes (naming the file and
the training command that makes one), a prefix of no steps, of NaN or infinite values, or as long
as the letter or longer.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pcaif_model.models import ModelFile, ModelFileError
from pcaif_model.pcrnn import PCRNN, check_rate
from pcaif_model.style import StyleCauses, check_prefix, continue_free, observe
from pcaif_model.validation import check_positive_int

__all__ = ["ContinuationSettings", "style_of", "continue_letters", "STYLE_TRAINING_COMMAND"]

STYLE_TRAINING_COMMAND = "pcaif train-visual --letters LETTERS --style-alpha-c A --out FILE"


@dataclass(frozen=True)
class ContinuationSettings:
    """How the causes are inferred from the prefix: α_h of the posterior, α_c of the causes, the
    presentations of the prefix (each restarts h, keeps c), the pull towards the letter's centre."""

    alpha_h: float = 0.1
    alpha_c: float = 0.0
    presentations: int = 1
    prior_weight: float = 0.0
    # start from the letter's learned training cause vector that best explains the prefix (the
    # RNNPB pre-search: every learned vector of the letter is tried); False: from the letter's centre
    search: bool = True

    def __post_init__(self) -> None:
        for name in ("alpha_h", "alpha_c", "prior_weight"):
            object.__setattr__(self, name, check_rate(name, getattr(self, name)))
        check_positive_int("presentations", self.presentations)


def style_of(mf: ModelFile, path: str | None = None) -> StyleCauses:
    """The model's style causes, or a clear error naming the file and how to make one."""
    if mf.style is None:
        where = f"the visual model {path}" if path else "this visual model"
        raise ModelFileError(f"{where} has no style causes, so it cannot continue a letter in its style; "
                             f"train one with `{STYLE_TRAINING_COMMAND}`")
    return mf.style


def continue_letters(mf: ModelFile, prefix: np.ndarray, steps: int, settings: ContinuationSettings,
                     labels: np.ndarray | None = None, path: str | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Continuations (B, steps − t₀, k) of the prefixes (B, t₀, k) of letters of ``steps`` steps.

    ``labels`` (B,): the letters, told; None: each letter hypothesis is tried at its centre and
    the one of the lowest prefix error (unit precision) is kept. Within the letter the causes
    start from its best learned vector (``settings.search``) or its centre and follow the paper's
    gradient while the prefix is seen. Returns the
    continuations, the inferred causes (B, p) and the letters used (B,)."""
    style = style_of(mf, path)
    model = mf.model
    prefix = check_prefix(prefix, steps, model.config.n_out)
    batch, seen, _ = prefix.shape
    centres = style.centres
    p = centres.shape[0]
    if labels is None:
        rows = np.repeat(np.arange(p)[None], batch, axis=0).reshape(-1)  # every hypothesis per trajectory
        tiled = np.repeat(prefix, p, axis=0)
        energy = _prefix_error(model, tiled, centres[rows], settings.alpha_h).reshape(batch, p)
        labels = energy.argmin(axis=1)
    labels = np.asarray(labels, dtype=int)
    if labels.shape != (batch,) or labels.min() < 0 or labels.max() >= p:
        raise ValueError(f"labels must be {batch} letter indices in [0, {p})")
    start = _best_style(model, style, prefix, labels, settings.alpha_h) if settings.search else centres[labels]
    state, causes = observe(model, prefix, start, settings.alpha_h, settings.alpha_c, settings.presentations,
                            centres[labels], settings.prior_weight)
    return continue_free(model, state, steps - seen), causes, labels


def _best_style(model: PCRNN, style: StyleCauses, prefix: np.ndarray, labels: np.ndarray, alpha_h: float) -> np.ndarray:
    """For each prefix, the learned cause vector of its letter with the lowest prefix error (B, p)."""
    out = np.empty((prefix.shape[0], style.causes.shape[1]))
    for c in np.unique(labels):
        rows = np.flatnonzero(labels == c)
        cands = style.causes[style.labels == c]
        k = len(cands)
        err = _prefix_error(model, np.repeat(prefix[rows], k, axis=0), np.tile(cands, (len(rows), 1)), alpha_h)
        out[rows] = cands[err.reshape(len(rows), k).argmin(axis=1)]
    return out


def _prefix_error(model: PCRNN, prefix: np.ndarray, causes: np.ndarray, alpha_h: float) -> np.ndarray:
    """Sum of squared prior errors (B,) of one more presentation of the prefix with the inferred causes."""
    state = model.reset(causes)
    total = np.zeros(prefix.shape[0])
    for t in range(prefix.shape[1]):
        pr = model.prior(state)
        post = model.posterior(pr, prefix[:, t], alpha_h)
        assert post.eps is not None  # a target was given
        total += np.sum(post.eps ** 2, axis=1)
        state = model.advance(pr, post)
    return total
