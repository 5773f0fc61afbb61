"""``pcaif bag plot --postures N``: the arm's posture over each episode of a graph bag, drawn from
the recorded ``joint_states`` (the body's measured joints θ) by forward kinematics
(:meth:`pcaif_model.arm.Arm.joint_points`): the links at N instants spread evenly over the
episode (first and last step included), over the pen's trace (``arm/pen`` when recorded, else the
forward kinematics of every joint state). One panel per episode, the legend outside the data.
The joints are taken by name (the first joint state's names; none: in the arm's order).

The numbers drawn are written beside the figure (same name, ``.json``): per episode the steps
drawn, their stamps, the points of every posture (base, joints, pen) and the recorded pen at those
steps, so a reader (or a test) checks the drawing against the bag."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pcaif_bag.bagio import Bag
from pcaif_bag.errors import BagError
from pcaif_bag.inspection import episode_series
from pcaif_model.arm import Arm, ArmConfig
from pcaif_model.joint_map import default_joint_names
from pcaif_model.jsonio import write_json

__all__ = ["EpisodePostures", "episode_postures", "plot_postures"]


@dataclass(frozen=True)
class EpisodePostures:
    """The postures drawn for one episode: ``steps`` (N,) the step indices, ``points`` (N, J + 1, 2)
    base, joints and pen at each; ``trace`` (T, 2) the pen over the whole episode; ``pen`` (N, 2)
    the recorded ``arm/pen`` at the steps drawn (None when the bag has no ``arm/pen``)."""

    episode: int | None
    letter: str | None
    steps: np.ndarray
    stamps: np.ndarray
    points: np.ndarray
    trace: np.ndarray
    pen: np.ndarray | None

    def to_dict(self) -> dict[str, Any]:
        return {"episode": self.episode, "letter": self.letter, "steps": self.steps.tolist(),
                "stamps_ns": self.stamps.tolist(), "joint_points": self.points.tolist(),
                "pen_tips": self.points[:, -1].tolist(),
                "recorded_pen": None if self.pen is None else self.pen.tolist()}


def episode_postures(path: str | Path, instants: int, arm: Arm, namespace: str | None = None) -> list[EpisodePostures]:
    """The postures at ``instants`` steps of every episode of the bag that recorded ``joint_states``."""
    if instants < 1:
        raise BagError(f"--postures must be ≥ 1 (instants per episode), got {instants}")
    with Bag(path) as bag:
        eps = episode_series(bag, ("joint_states", "pen"), namespace)
        order = _joint_order(bag, namespace, default_joint_names(arm.n_joints))
    out = []
    for e in eps:
        theta = e.get("joint_states")
        if theta is None or not theta.size:
            continue
        if theta.shape[1] != arm.n_joints:
            raise BagError(f"{path}: joint_states of episode {e.get('episode')} have {theta.shape[1]} joints, "
                           f"the arm drawn has {arm.n_joints} links (--link-lengths)")
        theta = theta[:, order]  # the arm's joint order
        steps = np.unique(np.linspace(0, len(theta) - 1, instants).round().astype(int))
        pen = e.get("pen")
        recorded = pen if pen is not None and pen.shape[0] == len(theta) else None
        trace = recorded if recorded is not None else arm.joint_points(theta)[:, -1]
        out.append(EpisodePostures(e.get("episode"), e.get("letter"), steps, e["stamps"][steps],
                                   arm.joint_points(theta[steps]), trace,
                                   None if recorded is None else recorded[steps]))
    if not out:
        raise BagError(f"{path}: no joint_states recorded: no posture to draw")
    return out


def _joint_order(bag: Bag, namespace: str | None, names: tuple[str, ...]) -> list[int]:
    """Where each of the arm's joints is in the bag's joint states (their first message's names;
    no names: the arm's order)."""
    topic = bag.graph_topic("joint_states", namespace, required=False)
    first = next(iter(bag.messages([topic])), None) if topic else None
    recorded = list(bag.deserialize(first).name) if first is not None else []
    if not recorded:
        return list(range(len(names)))
    if len(recorded) != len(names):
        raise BagError(f"{bag.path}: joint_states have {len(recorded)} joints {recorded}, the arm drawn has "
                       f"{len(names)} links (--link-lengths)")
    missing = [n for n in names if n not in recorded]
    if missing:
        raise BagError(f"{bag.path}: joint_states name the joints {recorded}, the arm drawn has {list(names)} "
                       f"({missing} missing)")
    return [recorded.index(n) for n in names]


def plot_postures(path: str | Path, out: str | Path, instants: int = 5, namespace: str | None = None,
                  config: ArmConfig | None = None) -> Path:
    """The figure (PNG) and beside it its numbers (JSON); the figure's path."""
    import matplotlib  # lazy: matplotlib only for plots

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # lazy: matplotlib only for plots

    arm = Arm(config or ArmConfig())
    eps = episode_postures(path, instants, arm, namespace)
    cols = min(len(eps), 4)
    rows = math.ceil(len(eps) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.4 * cols, 3.4 * rows + 0.6), squeeze=False,
                             constrained_layout=True)
    for ax in axes.flat[len(eps):]:
        ax.set_visible(False)
    shade = plt.get_cmap("Greys")
    for i, (ax, e) in enumerate(zip(axes.flat, eps)):
        first = i == 0
        ax.plot(e.trace[:, 0], e.trace[:, 1], color="tab:red", lw=1.6, label="pen trace (arm/pen)" if first else None)
        for k, (step, pts) in enumerate(zip(e.steps, e.points)):
            c = shade(0.35 + 0.6 * k / max(1, len(e.steps) - 1))
            ax.plot(pts[:, 0], pts[:, 1], "-o", color=c, lw=2.2, ms=3.5,
                    label="links at the steps drawn (darker: later)" if first and k == 0 else None)
            ax.annotate(f"t={step}", pts[-1], textcoords="offset points", xytext=(4, 4), fontsize=6, color=c)
        ax.plot(e.points[:, -1, 0], e.points[:, -1, 1], "o", mfc="none", mec="tab:red", ms=7,
                label="pen tip of the posture" if first else None)
        ax.plot(*arm.config.base, "ks", ms=6, label="base" if first else None)
        ax.set_title(f"{e.letter} (episode {e.episode}): {len(e.steps)} postures of {len(e.trace)} steps", fontsize=8)
        ax.set_aspect("equal", adjustable="datalim")
        ax.tick_params(labelsize=7)
        ax.set_xlabel("x (canvas units)", fontsize=7)
        ax.set_ylabel("y (canvas units)", fontsize=7)
    fig.legend(loc="outside upper center", ncol=4, fontsize=8)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    try:
        fig.savefig(out, dpi=110)
    finally:
        plt.close(fig)
    write_json(out.with_suffix(".json"), {"bag": str(path), "arm": arm.config.to_dict(), "instants": instants,
                                          "episodes": [e.to_dict() for e in eps]})
    return out
