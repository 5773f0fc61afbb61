"""Training a visual PC-RNN whose causes capture style (:mod:`pcaif_model.style`): every training
trajectory has its own cause vector, initialised at its letter's one-hot and learned with the
weights by the paper's cause update (α_c, the mean of the steps' updates once per iteration);
the weights learn by the paper's local rules on the episode schedule, as in
:func:`pcaif_apps.training.train_visual`."""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from tqdm import tqdm

from pcaif_model.data import LetterSplit
from pcaif_model.learning import LearningRates, LocalLearner
from pcaif_model.models import ModelFile
from pcaif_model.pcrnn import PCRNN, Posterior
from pcaif_model.pcrnn_parameters import PCRNNConfig
from pcaif_model.style import StyleCauses, cause_gradient
from pcaif_model.training_config import VisualTrainingConfig

__all__ = ["StyleTrainingConfig", "train_style_visual"]


@dataclass(frozen=True)
class StyleTrainingConfig:
    """The visual recipe and α_c, the rate of the per-trajectory causes."""

    visual: VisualTrainingConfig
    alpha_c: float = 1.0

    def __post_init__(self) -> None:
        if not np.isfinite(self.alpha_c) or self.alpha_c < 0:
            raise ValueError(f"alpha_c must be finite and ≥ 0, got {self.alpha_c}")


def train_style_visual(split: LetterSplit, cfg: StyleTrainingConfig, progress: bool = True) -> tuple[ModelFile, dict[str, Any]]:
    """Train the weights and one cause vector per training trajectory; the model file carries
    the learned causes (``ModelFile.style``)."""
    vc = cfg.visual
    rng = np.random.default_rng(vc.seed)
    pcfg = PCRNNConfig(n_hidden=vc.n_hidden, n_causes=len(split.letters), n_out=2, n_factors=vc.n_factors, tau=vc.tau)
    model = PCRNN.random(pcfg, rng).astype(np.dtype(vc.precision))
    rates = LearningRates.uniform(vc.lr_out, vc.lr_rec)
    learner = LocalLearner(model, rates, "episode")
    causes = model.one_hot(split.train_labels)
    targets = np.ascontiguousarray(split.train.transpose(1, 0, 2), dtype=model.dtype)
    steps = targets.shape[0]
    curve: list[float] = []
    t0 = time.perf_counter()
    with tqdm(total=vc.iterations, desc="visual (style)", disable=not progress, unit="it", mininterval=1.0) as bar:
        for it in range(vc.iterations):
            learner.rates = rates.scaled(out_factor=0.5 ** (it // vc.halve_every))
            state = model.reset(causes)
            grad = np.zeros_like(causes)
            sq = 0.0
            for t in range(steps):
                pr = model.prior(state)
                post: Posterior = model.posterior(pr, targets[t], vc.alpha_h)
                learner.observe(pr, post)
                grad += cause_gradient(model, pr, post)
                assert post.eps is not None
                sq += float(np.sum(post.eps * post.eps))
                state = model.advance(pr, post)
            learner.finish()
            causes = causes - cfg.alpha_c * grad / (steps - 1)
            mse = sq / split.train.size
            if not np.isfinite(mse) or not np.isfinite(causes).all():
                raise FloatingPointError(f"style training diverged at iteration {it} (MSE {mse})")
            curve.append(mse)
            if it % 50 == 0 or it == vc.iterations - 1:
                bar.set_postfix(mse=f"{mse:.4f}", refresh=False)
            bar.update(1)
    model = model.astype(np.float64)
    style = StyleCauses(causes=causes.astype(np.float64), labels=split.train_labels)
    metrics = {"final_mse": curve[-1], "iterations": vc.iterations, "seconds": time.perf_counter() - t0,
               "letters": list(split.letters), "config": {"visual": asdict(vc), "alpha_c": cfg.alpha_c},
               "cause_spread": style.spread().tolist(), "curve": {"mse": curve}}
    mf = ModelFile(model=model, kind="visual", letters=split.letters, preprocessing=split.preprocessing,
                   info={"training": asdict(vc), "style_alpha_c": cfg.alpha_c, "final_mse": curve[-1]})
    mf.style = style
    return mf, metrics
