"""What an experiment's episodes look like on the graph: the topics a :class:`~pcaif_model.episode.Trace`
is made of, the nodes' run-time parameters for one batch of episodes, and the conversion of the
received rows into the trace's signals."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from pcaif_model.episode import TRACE_SIGNALS, Trace
from pcaif_model.settings import EpisodeSettings

__all__ = ["TRACE_KEYS", "SCALAR_KEYS", "RECORDED_KEYS", "as_trace_signal", "node_settings", "episode_indices",
           "stack_episodes"]

TRACE_KEYS = tuple(TRACE_SIGNALS)  # graph topic keys equal the trace's signal names


SCALAR_KEYS = ("error_sq", "active")  # one-value JointStates; (T,) in the trace


RECORDED_KEYS = ("start", "begin", "status") + TRACE_KEYS  # what the experiment's bag holds


def as_trace_signal(key: str, rows: np.ndarray) -> np.ndarray:
    rows = np.asarray(rows, dtype=np.float64)
    if key in SCALAR_KEYS:
        rows = rows[:, 0]
        return rows.astype(bool) if key == "active" else rows
    return rows


def node_settings(settings: EpisodeSettings) -> dict[str, dict[str, Any]]:
    """The nodes' run-time parameters for one batch of episodes with ``settings`` (model files
    aside): the one place where the settings' fields become node parameters."""
    p = settings.perturbation
    return {
        "visual_pcrnn": {"alpha_h": settings.alpha_h_v},
        "motor_pcrnn": {"alpha_h": settings.alpha_h_m},
        "aif_controller": {"alpha_m": settings.alpha_m, "threshold": settings.threshold, "scale": settings.scale,
                           "rotation": settings.rotation, "weighting": settings.weighting.value,
                           "precision_tau": settings.precision.tau,
                           "precision_prior_variance": settings.precision.prior_variance,
                           "precision_prior_weight": settings.precision.prior_weight},
        "arm_sim": {"sigma2": float(p.sigma2), "t0": int(p.t0), "seed": int(p.seed), "perturbation": p.kind,
                    "steps": settings.steps},
    }


def episode_indices(labels: np.ndarray, episodes: Sequence[int] | None) -> list[int]:
    if episodes is None:
        return list(range(len(labels)))
    if len(episodes) != len(labels):
        raise ValueError(f"{len(labels)} labels but {len(episodes)} episode indices")
    return [int(e) for e in episodes]


def stack_episodes(episodes: Sequence[Mapping[str, np.ndarray]], keys: Sequence[str]) -> Trace:
    return Trace({k: np.stack([e[k] for e in episodes]) for k in keys})
