"""``pcaif bag plot-recognition``: from a bag of a recognising graph (``pcaif graph run
--recognize --bag DIR``, or demonstrations replayed into the visual node in mode infer), each
episode's written letter (``arm/pen``, or the ``visual/teacher`` demonstration) with the letter
the visual network recognised and its probability, and the probabilities of the letters over time
(``visual/causes``)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from pcaif_bag.bagio import Bag
from pcaif_bag.errors import BagError
from pcaif_bag.inspection import episode_series

__all__ = ["recognition_series", "plot_recognition"]


def _cause_names(bag: Bag, namespace: str | None) -> list[str]:
    """The letters the visual causes stand for: the ``name`` field of a ``visual/causes`` message."""
    topic = bag.graph_topic("c_v", namespace, required=True)
    assert topic is not None  # required=True raises when it is missing
    for m in bag.messages([topic]):
        return [str(n) for n in bag.deserialize(m).name]
    raise BagError(f"{bag.path}: {topic} holds no message")


def recognition_series(path: str | Path, namespace: str | None = None) -> tuple[list[str], list[dict[str, Any]]]:
    """The causes' letters and, per episode, {episode, letter, written (T, 2), beliefs (T, p),
    recognized, recognized_prob}."""
    with Bag(path) as bag:
        letters = _cause_names(bag, namespace)
        eps = episode_series(bag, ("c_v", "pen", "teacher"), namespace)
    out = []
    for e in eps:
        beliefs = e.get("c_v")
        if beliefs is None or not beliefs.size:
            continue
        written = next((e[k] for k in ("pen", "teacher") if k in e and e[k].size), np.zeros((0, 2)))
        k = int(np.argmax(beliefs[-1]))
        out.append({"episode": e.get("episode"), "letter": e.get("letter"), "written": written, "beliefs": beliefs,
                    "recognized": letters[k], "recognized_prob": float(beliefs[-1, k])})
    if not out:
        raise BagError(f"{path}: no episode with visual/causes to plot")
    return letters, out


def plot_recognition(path: str | Path, out: str | Path, namespace: str | None = None) -> Path:
    import matplotlib  # lazy: matplotlib only for plots

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # lazy: matplotlib only for plots

    letters, eps = recognition_series(path, namespace)
    n = len(eps)
    cols = min(n, 8)
    rows = math.ceil(n / cols)
    fig = plt.figure(figsize=(2.1 * cols, 3.9 * rows), constrained_layout=True)
    gs = fig.add_gridspec(2 * rows, cols, height_ratios=[1.4, 1.0] * rows)
    for i, e in enumerate(eps):
        r, c = divmod(i, cols)
        right = e["recognized"] == e["letter"]
        ax = fig.add_subplot(gs[2 * r, c])
        w = e["written"]
        if w.size:
            ax.plot(w[:, 0], w[:, 1], color="tab:red", lw=1.6)
            ax.plot(w[:1, 0], w[:1, 1], "o", color="tab:red", ms=3)
        ax.set_title(f"wrote {e['letter']} → {e['recognized']} (p = {e['recognized_prob']:.2f})", fontsize=8,
                     color="black" if right else "tab:red")
        ax.set_aspect("equal", adjustable="datalim")
        ax.tick_params(labelsize=6)
        ax.set_xlabel("x (canvas units)", fontsize=7)
        if c == 0:
            ax.set_ylabel("y", fontsize=7)
        ax = fig.add_subplot(gs[2 * r + 1, c])
        b = e["beliefs"]
        steps = np.arange(len(b))
        true = letters.index(e["letter"]) if e["letter"] in letters else None
        for k in np.argsort(b.max(axis=0))[::-1][:3]:
            color, lw = ("tab:green", 1.6) if k == true else ("0.55", 0.9)
            ax.plot(steps, b[:, k], color=color, lw=lw)
            t = int(np.argmax(b[:, k]))
            ax.text(t, b[t, k], letters[k], fontsize=10, fontweight="bold", va="bottom", color=color,
                    ha="right" if t > 0.8 * len(b) else "left" if t < 0.1 * len(b) else "center",
                    bbox={"boxstyle": "round,pad=0.1", "facecolor": "white", "edgecolor": "none", "alpha": 0.8})
        ax.set_ylim(-0.02, 1.08)
        ax.set_xlabel("step", fontsize=7)
        if c == 0:
            ax.set_ylabel("p(letter)", fontsize=7)
        ax.tick_params(labelsize=6)
    acc = np.mean([e["recognized"] == e["letter"] for e in eps])
    fig.suptitle(f"the visual network recognises what was written: {acc:.0%} of {n} episodes "
                 f"(green: the written letter's probability; grey: the runners-up, labelled at their peak)", fontsize=9)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
