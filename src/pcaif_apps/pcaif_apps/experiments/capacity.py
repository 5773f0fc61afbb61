"""Fig. 6: test reconstruction error against the number of letters, for

- this architecture (n = 50): a visual PC-RNN trained on the letters, then a motor PC-RNN trained
  through the controller with the visual prediction as only supervision (local rules, no BPTT),
  with the notebook's motor rates at every letter count;
- MTRNN with n = 50 and n = 100, trained as in appendix A (:mod:`pcaif_apps.baselines.mtrnn`);
- RNN+FM (n = 50), trained by BPTT through the forward model (:mod:`pcaif_apps.baselines.rnn_fm`).

The letters are the first p of the data set's alphabet (a, b, c, d, e, g, h, l, m, n, o, p, q, r,
s, u), the split is the file-order one (20 training, 20 test per letter). Reconstruction error:
the mean distance between what the arm draws (free run, no control) and the test letters. Mean
and 95 % t confidence interval over seeds (model initialisation, babbling).

Every (model, letter count, seed) is an independent run of the sweep (``--jobs N``, ``--dask
ADDRESS``: :mod:`~pcaif_apps.experiments.sweep`). Results are written after every trained model,
in the serial order (the JSON can be read while the run goes on, ``complete`` false until every
run is in); a run resumes from the models already in the JSON whose own training settings are unchanged (letter
counts and seeds may differ: the models already trained for the requested ones are kept).

"Competitive" (the paper's word) is judged as: our mean error, averaged over the letter counts,
is at most 1.25 times the MTRNN (n = 50)'s, and at no letter count worse than twice it.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict
from typing import Any

import numpy as np

from pcaif_apps.baselines.mtrnn import MTRNNConfig, train_mtrnn
from pcaif_apps.baselines.rnn_fm import RNNFMConfig, train_rnn_fm
from pcaif_apps.experiments.context import Context
from pcaif_apps.experiments.distance import mean_distance
from pcaif_apps.experiments.figures import figure, save_figure
from pcaif_apps.experiments.sweep import Run
from pcaif_apps.training import (
    MotorTrainingConfig,
    VisualTrainingConfig,
    free_run_motor,
    train_motor,
    train_visual,
)
from pcaif_model.arm import Arm
from pcaif_model.data import LetterSplit

MODELS = ("ours_n50", "mtrnn_n50", "mtrnn_n100", "rnn_fm_n50")
# the settings each model is trained with: a model's runs are kept on resume while these do not change
MODEL_SETTINGS = {"ours_n50": ("visual", "motor"), "mtrnn_n50": ("mtrnn",),
                  "mtrnn_n100": ("mtrnn",), "rnn_fm_n50": ("rnn_fm",)}
# relative training time of each model (measured, quick sizes): parallel sweeps start the longest first
COST = {"ours_n50": 15.0, "mtrnn_n50": 5.0, "mtrnn_n100": 8.0, "rnn_fm_n50": 1.0}
COMPETITIVE_MEAN_RATIO = 1.25
COMPETITIVE_MAX_RATIO = 2.0


def settings(ctx: Context) -> dict[str, Any]:
    quick = ctx.quick
    return {
        "letter_counts": [int(p) for p in (ctx.letter_counts or ctx.size((3,), (1, 2, 4, 8, 12, 16, 20)))],
        "seeds": ctx.n_seeds(1, 3),
        "visual": asdict(VisualTrainingConfig(n_hidden=50, iterations=300 if quick else 2000,
                                              halve_every=150 if quick else 1000, precision="float64")),
        "motor": asdict(MotorTrainingConfig(n_hidden=50, iterations=1500 if quick else 10000,
                                            eval_every=10**9)),
        "mtrnn": asdict(MTRNNConfig(babbling_iterations=300 if quick else 3000,
                                    imitation_iterations=200 if quick else 2000,
                                    inference_steps=5 if quick else 10)),
        "rnn_fm": asdict(RNNFMConfig(iterations=500 if quick else 5000)),
    }


def _ci95(values: list[float]) -> tuple[float, float]:
    v = np.asarray(values, dtype=float)
    if v.size < 2:
        return float(v.mean()), 0.0
    from scipy import stats  # lazy: scipy only for this experiment's test

    half = float(stats.t.ppf(0.975, v.size - 1) * v.std(ddof=1) / np.sqrt(v.size))
    return float(v.mean()), half


def train_one(model: str, split: LetterSplit, seed: int, st: dict[str, Any], arm: Arm) -> dict[str, Any]:
    p = len(split.letters)
    targets = np.stack([split.train[split.train_labels == i].mean(axis=0) for i in range(p)])
    labels = np.arange(p)
    t0 = time.perf_counter()
    if model == "ours_n50":
        vcfg = VisualTrainingConfig(**{**st["visual"], "seed": seed})
        mcfg = MotorTrainingConfig(**{**st["motor"], "seed": seed})
        visual, _ = train_visual(split, vcfg, progress=False)
        motor, _ = train_motor(visual, split, mcfg, progress=False)
        _, drawn = free_run_motor(motor.model, labels, split.preprocessing.steps, arm)
        params = sum(v.size for k, v in motor.model.weights.as_dict().items() if k != "h_init")
    elif model.startswith("mtrnn"):
        n = int(model.split("_n")[1])
        res = train_mtrnn(targets, MTRNNConfig(**{**st["mtrnn"], "n_hidden": n, "seed": seed}), arm)
        drawn, params = res["drawn"], res["parameters"]
    elif model == "rnn_fm_n50":
        res = train_rnn_fm(targets, RNNFMConfig(**{**st["rnn_fm"], "seed": seed}), arm)
        drawn, params = res["drawn"], res["parameters"]
    else:
        raise ValueError(f"unknown model {model!r}")
    err = mean_distance(drawn, labels, split)
    return {"model": model, "letters": p, "seed": seed, "test_error": err["mean"], "per_letter": err["per_letter"],
            "train_error": mean_distance(drawn, labels, split, which="train")["mean"],
            "parameters": int(params), "seconds": time.perf_counter() - t0}


def summarise(runs: list[dict[str, Any]], counts: list[int]) -> dict[str, Any]:
    out = {}
    for m in MODELS:
        rows: dict[str, list[Any]] = {"letters": [], "mean": [], "ci95": [], "n": []}
        for p in counts:
            vals = [r["test_error"] for r in runs if r["model"] == m and r["letters"] == p]
            if vals:
                mean, half = _ci95(vals)
                rows["letters"].append(p)
                rows["mean"].append(mean)
                rows["ci95"].append(half)
                rows["n"].append(len(vals))
        out[m] = rows
    return out


def competitiveness(summary: dict[str, Any]) -> dict[str, Any]:
    ours, mt = summary["ours_n50"], summary["mtrnn_n50"]
    common = [p for p in ours["letters"] if p in mt["letters"]]
    if not common:
        return {"compared_letter_counts": [], "competitive": None}
    o = np.array([ours["mean"][ours["letters"].index(p)] for p in common])
    m = np.array([mt["mean"][mt["letters"].index(p)] for p in common])
    ratio = o / m
    extra = {}
    for name in ("mtrnn_n100", "rnn_fm_n50"):
        other = summary[name]
        if all(p in other["letters"] for p in common):
            ref = np.array([other["mean"][other["letters"].index(p)] for p in common])
            extra[f"ratio_ours_over_{name}"] = (o / ref).tolist()
    return {"compared_letter_counts": common, "ratio_ours_over_mtrnn50": ratio.tolist(), **extra,
            "mean_ratio": float(o.mean() / m.mean()), "max_ratio": float(ratio.max()),
            "definition": f"mean(ours)/mean(MTRNN n=50) <= {COMPETITIVE_MEAN_RATIO} and ours <= "
                          f"{COMPETITIVE_MAX_RATIO} x MTRNN n=50 at every letter count",
            "competitive": bool(o.mean() / m.mean() <= COMPETITIVE_MEAN_RATIO and ratio.max() <= COMPETITIVE_MAX_RATIO)}


def plot(ctx: Context, summary: dict[str, Any]) -> str:
    fig, axes = figure(1, size=4.2, aspect=0.8)
    ax = axes[0, 0]
    names = {"ours_n50": "ours (n=50)", "mtrnn_n50": "MTRNN (n=50)", "mtrnn_n100": "MTRNN (n=100)",
             "rnn_fm_n50": "RNN+FM (n=50)"}
    for m in MODELS:
        s = summary[m]
        if not s["letters"]:
            continue
        mean, ci = np.array(s["mean"]), np.array(s["ci95"])
        ax.plot(s["letters"], mean, "o-", label=names[m])
        ax.fill_between(s["letters"], mean - ci, mean + ci, alpha=0.2)
    ax.set_xlabel("number of letters")
    ax.set_ylabel("test reconstruction error")
    ax.set_yscale("log")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return save_figure(fig, ctx.path("fig06_capacity.png"))


def run(ctx: Context) -> dict[str, Any]:
    started = time.perf_counter()
    st = settings(ctx)
    ds = ctx.dataset()
    arm = Arm()
    path = ctx.path("capacity.json")
    runs: list[dict[str, Any]] = []
    if path.is_file():
        try:
            old = json.loads(path.read_text())
            now, prev = json.loads(json.dumps(st)), old.get("numbers", {}).get("settings", {})
            kept = {m for m, keys in MODEL_SETTINGS.items() if all(k in prev and prev[k] == now[k] for k in keys)}
            if old.get("quick") == ctx.quick and kept:
                runs = [r for r in old["numbers"]["runs"]
                        if r["model"] in kept and r["letters"] in st["letter_counts"] and r["seed"] < st["seeds"]]
                ctx.log(f"capacity: resuming with {len(runs)} trained models from {path}")
        except (json.JSONDecodeError, KeyError):
            runs = []
    done = {(r["model"], r["letters"], r["seed"]) for r in runs}
    numbers: dict[str, Any] = {}
    order = {(m, p, seed): k for k, (seed, p, m) in enumerate(
        (seed, p, m) for seed in range(st["seeds"]) for p in st["letter_counts"] for m in MODELS)}

    def write() -> None:
        nonlocal numbers
        runs.sort(key=lambda r: order[(r["model"], r["letters"], r["seed"])])  # the serial order, however they finish
        summary = summarise(runs, st["letter_counts"])
        figures = [plot(ctx, summary)]  # redrawn after every model: a partial run has its figure
        numbers = {"settings": st, "runs": runs, "summary": summary, "competitiveness": competitiveness(summary),
                   "complete": len(runs) == len(MODELS) * len(st["letter_counts"]) * st["seeds"],
                   "training_seconds_total": float(sum(r["seconds"] for r in runs))}
        ctx.write_result("capacity", {"numbers": numbers, "figures": figures}, started)

    def finished(_: int, r: dict[str, Any]) -> None:
        runs.append(r)
        ctx.log(f"capacity: {r['model']} p={r['letters']} seed={r['seed']}: test error {r['test_error']:.3f} "
                f"({r['seconds']:.0f} s)")
        write()

    # seeds outermost: a partial serial run already has every letter count
    todo = [Run(f"{m} p={p} seed={seed}", train_one, (m, ctx.split(tuple(ds.alphabet[:p])), seed, st, arm), COST[m])
            for seed in range(st["seeds"]) for p in st["letter_counts"] for m in MODELS if (m, p, seed) not in done]
    ctx.map("capacity", todo, on_result=finished)
    write()
    return numbers
