"""The paper's experiments through the node graph, recorded to a bag, and again from the bag.

An experiment of :mod:`pcaif_apps.experiments` runs its episodes through ``ctx.run(...)``, that
is through the context's :class:`~pcaif_model.settings.EpisodeBatchRunner`, whose in-process
implementation is :class:`pcaif_apps.experiments.runner.InProcessRunner` (the
:class:`~pcaif_model.episode.EpisodeRunner` loop). This module gives it two more implementations
with the same ``run`` and the same result (a :class:`~pcaif_model.episode.Trace`):

- :class:`GraphArchitecture`: the four nodes as processes, started once, plus the bag recorder.
  Each call sets the call's :class:`~pcaif_model.settings.EpisodeSettings` and model files as
  run-time parameters of the nodes (their SetParametersAtomically services, between episodes),
  then runs one episode per row of ``labels`` (episode index = row, so the arm draws the same disturbances as the in-process
  batch) and returns what the graph published, collected by the runner's listener.
- :class:`BagArchitecture`: the same calls answered from the recorded bag, in call order (each
  call takes the next ``len(labels)`` episodes, checked against the letters and indices asked for).

:func:`run_experiment_through_graph` runs an experiment three times: in-process, through the graph
(recording the bag) and from the bag, and compares their numbers. The gain selection on training
letters (``control_gains`` / ``correction_gain``) stays in-process: it is the same in all three.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from pcaif_apps.experiments import RUNNER_EXPERIMENTS, run_experiment
from pcaif_apps.experiments.runner import InProcessRunner
from pcaif_graph.bag_architecture import BagArchitecture
from pcaif_graph.compare import compare_numbers
from pcaif_graph.graph_architecture import GraphArchitecture
from pcaif_model.arm import Arm
from pcaif_model.episode import Trace
from pcaif_model.jsonio import write_json
from pcaif_model.pcrnn import PCRNN
from pcaif_model.settings import EpisodeSettings

__all__ = ["GRAPH_EXPERIMENTS", "GraphArchitecture", "BagArchitecture", "compare_numbers",
           "run_experiment_through_graph"]

GRAPH_EXPERIMENTS = RUNNER_EXPERIMENTS  # the experiments whose episodes can run through the graph


def _progress(total: int, desc: str) -> tqdm[Any]:
    return tqdm(total=total, desc=desc, unit="episode", dynamic_ncols=True,
                mininterval=2.0 if sys.stderr.isatty() else 30.0)


class _CountingRunner(InProcessRunner):
    """In-process, counting the episodes of each call (for the progress of the other two passes)."""

    def __init__(self) -> None:
        self.counted: list[int] = []

    def run(self, visual: PCRNN, motor: PCRNN, arm: Arm, labels: np.ndarray, settings: EpisodeSettings,
            episodes: Sequence[int] | None = None) -> Trace:
        trace = super().run(visual, motor, arm, labels, settings, episodes)
        self.counted.append(int(trace["o_v"].shape[0]))
        return trace


def run_experiment_through_graph(name: str, ctx_factory: Callable[[Path], Any], out: Path, *,
                                 bag: Path | None = None, tolerance: float = 1e-9, prefer_install: bool = True,
                                 domain_id: int | None = None, log: Callable[[str], None] = print) -> dict[str, Any]:
    """Run experiment ``name`` in-process (``out/inprocess``), through the graph recording ``bag``
    (default ``out/graph/bag``; results in ``out/graph``) and from that bag (``out/from_bag``);
    write ``out/<name>_graph_check.json`` with the three numbers compared. ``ctx_factory(dir)``
    makes the experiment's Context writing into ``dir``."""
    if name not in GRAPH_EXPERIMENTS:
        raise ValueError(f"experiment {name!r} does not run through the graph; choose from {', '.join(GRAPH_EXPERIMENTS)}")
    out = Path(out)
    bag = Path(bag) if bag else out / "graph" / "bag"
    if bag.exists():
        raise FileExistsError(f"{bag}: exists already; the recorder never overwrites a bag")
    timings = {}
    t = time.perf_counter()
    ctx = ctx_factory(out / "inprocess")
    ctx.runner = counting = _CountingRunner()
    inproc = run_experiment(name, ctx)
    counted = counting.counted  # episodes per call
    timings["inprocess_seconds"] = time.perf_counter() - t
    log(f"{name}: in-process done in {timings['inprocess_seconds']:.1f} s ({len(counted)} calls, "
        f"{sum(counted)} episodes)")

    t = time.perf_counter()
    gctx = ctx_factory(out / "graph")
    visual, motor, _ = gctx.models()
    graph = GraphArchitecture(visual, motor, out / "graph" / "work", bag=bag, prefer_install=prefer_install,
                              domain_id=domain_id, log=log)
    with graph, _progress(sum(counted), f"{name} through the graph") as bar:
        graph.progress = bar
        gctx.runner = graph
        through_graph = run_experiment(name, gctx)
    exits = graph.exit_codes
    if exits.get("pcaif_recorder") != 0:
        raise RuntimeError(f"the bag recorder exited with status {exits.get('pcaif_recorder')}: {bag} may be incomplete "
                           f"(log: {out / 'graph' / 'work' / 'logs' / 'pcaif_recorder.log'})")
    timings["graph_seconds"] = time.perf_counter() - t
    steps = graph.steps
    log(f"{name}: through the graph done in {timings['graph_seconds']:.1f} s ({graph.calls} calls, "
        f"{graph.episodes} episodes, {graph.episodes / max(graph.busy_seconds, 1e-9):.1f} episodes/s while running)")

    t = time.perf_counter()
    bctx = ctx_factory(out / "from_bag")
    replay = BagArchitecture(bag, visual.letters)
    if replay.ordering != "wall clock":
        log(f"{name}: the bag's events carry no wall_ns (recorded before they did): settings are matched to "
            "episodes in arrival order")
    bctx.runner = replay
    from_bag = run_experiment(name, bctx)
    timings["from_bag_seconds"] = time.perf_counter() - t
    if replay.left_over():
        raise ValueError(f"{bag}: {replay.left_over()} recorded episodes were not asked for by the experiment")
    g_vs_i = compare_numbers(through_graph, inproc)
    b_vs_g = compare_numbers(from_bag, through_graph)
    agree = all(c["max_abs_difference"] <= tolerance and not c["mismatched"] for c in (g_vs_i, b_vs_g))
    report = {
        "experiment": name, "quick": bool(ctx.quick), "tolerance": tolerance, "agree": agree,
        "graph_vs_inprocess": g_vs_i, "bag_vs_graph": b_vs_g,
        "graph_calls": graph.calls, "graph_episodes": graph.episodes, "graph_steps": steps,
        "graph_episode_seconds": graph.busy_seconds, "bag": str(bag), "node_exit_codes": exits,
        **timings,
        "results": {"inprocess": str(out / "inprocess" / f"{name}.json"), "graph": str(out / "graph" / f"{name}.json"),
                    "from_bag": str(out / "from_bag" / f"{name}.json")},
    }
    write_json(out / f"{name}_graph_check.json", report)
    return report
