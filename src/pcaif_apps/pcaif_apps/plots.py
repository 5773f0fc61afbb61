"""Figures (matplotlib, PNG): visual predictions, what the arm writes, training curves."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from pcaif_apps.training import free_run_motor, predict_visual
from pcaif_model.arm import Arm, ArmConfig
from pcaif_model.data import DataError, letter_split, load_character_trajectories
from pcaif_model.models import load_model

__all__ = ["plot_models", "plot_letters", "plot_training_curves", "draw_arm", "figure"]


def figure(ncols: int, nrows: int = 1, size: float = 3.2, legend_below: bool = False) -> tuple[Any, Any]:
    """A grid of panels; ``legend_below``: room for a figure legend under them (constrained layout)."""
    import matplotlib  # lazy: matplotlib only when a figure is drawn

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # lazy: matplotlib only when a figure is drawn

    fig, axes = plt.subplots(nrows, ncols, figsize=(size * ncols, size * nrows + (0.5 if legend_below else 0.0)),
                             squeeze=False, layout="constrained" if legend_below else None)
    return fig, axes


def save(fig: Any, path: Path) -> Path:
    import matplotlib.pyplot as plt  # lazy: matplotlib only when a figure is drawn

    path.parent.mkdir(parents=True, exist_ok=True)
    if fig.get_layout_engine() is None:
        fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def draw_arm(ax: Any, points: np.ndarray, **kw: Any) -> None:
    """Draw one arm configuration, ``points`` (J + 1, 2) from Arm.link_points."""
    ax.plot(points[:, 0], points[:, 1], "-o", color=kw.get("color", "0.55"), lw=kw.get("lw", 1.5), ms=3, alpha=kw.get("alpha", 0.6))


def plot_letters(
    path: Path,
    letters: Sequence[str],
    visual: np.ndarray,
    written: np.ndarray | None = None,
    references: list[np.ndarray] | None = None,
    arms: np.ndarray | None = None,
    title: str = "",
    written_label: str = "arm (motor RNN through f)",
) -> Path:
    """One panel per letter: the visual prediction oᵛ (dashed), what the arm wrote, reference
    trajectories (grey) and arm postures ``arms`` (p, K, J + 1, 2); the legend below the panels
    (never over a letter), axes in canvas units."""
    fig, axes = figure(len(letters), legend_below=True)
    for i, c in enumerate(letters):
        ax = axes[0, i]
        if references is not None:
            for r in references[i]:
                ax.plot(r[:, 0], r[:, 1], color="0.8", lw=0.8)
        if arms is not None:
            for pts in arms[i]:
                draw_arm(ax, pts)
        ax.plot(visual[i, :, 0], visual[i, :, 1], "k--", lw=1.5, label="visual prediction oᵛ")
        if written is not None:
            ax.plot(written[i, :, 0], written[i, :, 1], color="tab:red", lw=2, label=written_label)
        ax.set_title(f"{title} {c}".strip())
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
        ax.set_xlabel("x (canvas units)")
        if i == 0:
            ax.set_ylabel("y (canvas units)")
    if references is not None:
        axes[0, 0].plot([], [], color="0.8", lw=0.8, label="test letters of the data set")
    fig.legend(*axes[0, 0].get_legend_handles_labels(), loc="outside lower center", ncol=3, fontsize=8)
    return save(fig, path)


def has_training_curve(metrics: dict[str, Any]) -> bool:
    """Whether a metrics JSON is a training run's (``pcaif train-visual`` / ``train-motor``)."""
    curve = metrics.get("curve")
    return isinstance(curve, dict) and "iteration" in curve and ("mse" in curve or "tracking_distance" in curve)


def plot_training_curves(path: Path, metrics: list[tuple[str, dict[str, Any]]]) -> Path:
    """Visual MSE and motor tracking / test distance against iterations, a panel per
    (name, metrics) of a training run."""
    fig, axes = figure(max(len(metrics), 1), size=4.0)
    for ax, (name, m) in zip(axes[0], metrics):
        curve = m["curve"]
        it = curve["iteration"]
        if "mse" in curve:
            ax.semilogy(it, curve["mse"], label="training MSE")
            ax.set_title(f"visual training ({name})")
        if "tracking_distance" in curve:
            ax.plot(it, curve["tracking_distance"], label="tracking ‖f(m) − oᵛ‖")
            ax.plot(it, curve["test_distance"], label="test ‖f(m) − test letters‖")
            if "visual_test_distance" in m:
                ax.axhline(m["visual_test_distance"], color="k", ls=":", label="visual prediction to test")
            ax.set_title(f"motor training ({name})")
        ax.set_xlabel("iteration")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    return save(fig, path)


def plot_models(
    visual_path: str | Path,
    motor_path: str | Path | None,
    out: Path,
    metrics: Sequence[str | Path] = (),
    data: str | None = None,
) -> list[Path]:
    """The figures of ``pcaif plot``; returns the files written."""
    visual = load_model(visual_path, kind="visual")
    letters = visual.letters
    steps = visual.preprocessing.steps
    o_v = predict_visual(visual.model, np.arange(len(letters)), steps)
    refs = None
    try:
        split = letter_split(load_character_trajectories(data), letters, pre=visual.preprocessing)
        refs = [split.test[split.test_labels == i] for i in range(len(letters))]
    except (DataError, ValueError):
        if data is not None:
            raise
    written = [plot_letters(out / "visual_prediction.png", letters, o_v, references=refs, title="predicted")]
    if motor_path:
        motor = load_model(motor_path, kind="motor")
        if motor.letters != letters:
            raise ValueError(f"motor model letters {motor.letters} differ from the visual model's {letters}")
        arm = Arm(motor.arm or ArmConfig())
        m, drawn = free_run_motor(motor.model, np.arange(len(letters)), steps, arm)
        picks = np.linspace(0, steps - 1, 5).astype(int)
        arms = np.stack([arm.link_points(m[i, picks]) for i in range(len(letters))])
        written.append(plot_letters(out / "motor_writing.png", letters, o_v, drawn, refs, arms, title="arm writes"))
    # the training runs among the metrics files (a glob such as models/*.json also names others)
    runs = [(Path(p).stem, m) for p in metrics for m in [json.loads(Path(p).read_text())] if has_training_curve(m)]
    if metrics and not runs:
        raise ValueError(f"none of {[str(p) for p in metrics]} is the metrics JSON of a training run "
                         "(pcaif train-visual / train-motor --metrics)")
    if runs:
        written.append(plot_training_curves(out / "training_curves.png", runs))
    return written
