"""The paper's experiments through the node graph, recorded to a bag, and again from the bag.

An experiment of :mod:`pcaif_core.experiments` runs its episodes through ``ctx.run(...)``, whose
in-process implementation is :func:`pcaif_core.experiments.common.run_architecture` (the
:class:`~pcaif_core.episode.EpisodeRunner` loop). This module gives it two more implementations
with the same signature and the same result (a :class:`~pcaif_core.episode.Trace`):

- :class:`GraphArchitecture`: the four nodes as processes, started once, plus the bag recorder.
  Each call sets the call's gains, perturbation and model files as run-time parameters of the
  nodes (their SetParametersAtomically services, between episodes), then runs one episode per row of
  ``labels`` (episode index = row, so the arm draws the same disturbances as the in-process
  batch) and returns what the graph published, collected by the runner's listener.
- :class:`BagArchitecture`: the same calls answered from the recorded bag, in call order (each
  call takes the next ``len(labels)`` episodes, checked against the letters and indices asked for).

:func:`run_experiment_through_graph` runs an experiment three times: in-process, through the graph
(recording the bag) and from the bag, and compares their numbers. The gain selection on training
letters (``control_gains`` / ``correction_gain``) stays in-process: it is the same in all three.
"""

from __future__ import annotations

import json
import math
import numbers
import os
import time
from pathlib import Path
from typing import Any, Callable, Optional, Sequence

import numpy as np

from pcaif_core.arm import Arm
from pcaif_core.episode import TRACE_SIGNALS, PerturbationConfig, Trace
from pcaif_core.models import ModelFile, save_model
from pcaif_core.pcrnn import PCRNN

from pcaif_ros import topics

__all__ = ["GRAPH_EXPERIMENTS", "GraphArchitecture", "BagArchitecture", "compare_numbers",
           "run_experiment_through_graph"]

# experiments whose episodes can run through the graph (the issue asks for these two)
GRAPH_EXPERIMENTS = ("perturbation", "impairment")

TRACE_KEYS = tuple(TRACE_SIGNALS)  # graph topic keys equal the trace's signal names
SCALAR_KEYS = ("error_sq", "active")  # one-value JointStates; (T,) in the trace
RECORDED_KEYS = ("start", "begin", "status") + TRACE_KEYS  # what the experiment's bag holds


def _as_trace_signal(key: str, rows: np.ndarray) -> np.ndarray:
    rows = np.asarray(rows, dtype=np.float64)
    if key in SCALAR_KEYS:
        rows = rows[:, 0]
        return rows.astype(bool) if key == "active" else rows
    return rows


def node_settings(alpha_m: float = 0.0, alpha_h_m: float = 0.0, alpha_h_v: float = 0.0, threshold: float = 0.0,
                  scale: float = 1.0, rotation: float = 0.0, perturbation: PerturbationConfig = PerturbationConfig(),
                  steps: int = 60, offset: bool = False) -> dict[str, dict]:
    """The nodes' run-time parameters for one ``run_architecture`` call (model files aside)."""
    return {
        "visual_pcrnn": {"alpha_h": float(alpha_h_v)},
        "motor_pcrnn": {"alpha_h": float(alpha_h_m)},
        "aif_controller": {"alpha_m": float(alpha_m), "threshold": float(threshold), "scale": float(scale),
                           "rotation": float(rotation)},
        "arm_sim": {"sigma2": float(perturbation.sigma2), "t0": int(perturbation.t0), "seed": int(perturbation.seed),
                    "perturbation": "offset" if offset else perturbation.kind, "steps": int(steps)},
    }


def _episode_indices(labels: np.ndarray, episodes: Optional[Sequence[int]]) -> list[int]:
    if episodes is None:
        return list(range(len(labels)))
    if len(episodes) != len(labels):
        raise ValueError(f"{len(labels)} labels but {len(episodes)} episode indices")
    return [int(e) for e in episodes]


def _stack(episodes: list[dict], keys: Sequence[str]) -> Trace:
    return Trace({k: np.stack([e[k] for e in episodes]) for k in keys})


class GraphArchitecture:
    """``run_architecture`` through the live four-node graph (see the module docstring).

    ``visual`` / ``motor``: the experiment's model files (their letters and arm); PC-RNNs the
    experiment passes that are not these (e.g. impaired copies) are written to ``work_dir`` and
    loaded by the node through its ``model`` parameter."""

    def __init__(self, visual: ModelFile, motor: ModelFile, work_dir: Path, bag: Optional[Path] = None,
                 namespace: str = topics.DEFAULT_NAMESPACE, prefer_install: bool = True,
                 domain_id: Optional[int] = None, episode_timeout: float = 60.0,
                 log: Callable[[str], None] = lambda s: None) -> None:
        self.visual, self.motor = visual, motor
        self.work_dir = Path(work_dir)
        self.work_dir.mkdir(parents=True, exist_ok=True)
        self.bag = Path(bag) if bag else None
        self.namespace = namespace
        self.prefer_install = prefer_install
        self.domain_id = domain_id
        self.episode_timeout = episode_timeout
        self.log = log
        self._files: dict[int, tuple[PCRNN, str]] = {}  # id(model) -> (model kept alive, file)
        self._current: dict[str, dict] = {}
        self.procs = self.client = None
        self.calls = 0
        self.episodes = 0
        self.steps = 0
        self.busy_seconds = 0.0
        self.exit_codes: dict = {}
        self.progress = None  # a tqdm bar counting episodes, if set

    # -- graph lifetime ---------------------------------------------------------------------------
    def start(self) -> "GraphArchitecture":
        from pcaif_graph.launcher import GraphClient, GraphProcesses, start_recorder

        os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        vfile = self._model_file(self.visual.model, "visual")
        mfile = self._model_file(self.motor.model, "motor")
        arm = {k: ([float(x) for x in v] if isinstance(v, (list, tuple)) else float(v))
               for k, v in (self.motor.arm.to_dict().items() if self.motor.arm else ())}
        timeout = {"timeout": 10.0}  # a loaded machine is slow, not broken
        params = {"visual_pcrnn": {"model": vfile, "mode": "predict", "alpha_h": 0.0, "publish_markers": False,
                                   **timeout},
                  "motor_pcrnn": {"model": mfile, "alpha_h": 0.0, **timeout},
                  "aif_controller": {"alpha_m": 0.0, **arm, "timeout": 8.0},
                  "arm_sim": {"publish_markers": False, **arm, **timeout}}
        self.procs = GraphProcesses(params, namespace=self.namespace, log_dir=self.work_dir / "logs",
                                    prefer_install=self.prefer_install, domain_id=self.domain_id)
        self.procs.start()
        try:
            self.client = GraphClient(self.namespace, listen=TRACE_KEYS, domain_id=self.domain_id)
            self.client.wait_for_graph(self.procs, 60.0)
            if self.bag is not None:
                start_recorder(self.procs, self.client, str(self.bag), self.namespace, self.prefer_install,
                               keys=RECORDED_KEYS)
            self._current = {n: dict(v) for n, v in params.items()}
            for node, values in node_settings().items():  # the complete starting point, into the bag's status
                self.client.set_parameters(node, values)
                self._current[node].update(values)
        except BaseException:
            self.stop()  # a graph that did not come up is not left running
            raise
        self.log(f"graph up ({', '.join(f'{n} from {w}' for n, w in self.procs.where.items())}), logs in "
                 f"{self.procs.log_dir}" + (f", recording to {self.bag}" if self.bag else ""))
        return self

    def stop(self) -> dict:
        """Stop the recorder (the bag is finalised) and the nodes; their exit codes."""
        codes: dict = {}
        if self.procs is None:
            return codes
        import signal
        import threading

        # a second Ctrl-C must not leave the nodes running (they have sessions of their own)
        old = signal.signal(signal.SIGINT, signal.SIG_IGN) if threading.current_thread() is threading.main_thread() else None
        try:
            if self.client is not None and "pcaif_recorder" in self.procs.procs:
                self.client.spin_for(0.5)
                codes["pcaif_recorder"] = self.procs.stop_one("pcaif_recorder", timeout=60.0)
        finally:
            if self.client is not None:
                self.client.close()
            codes.update(self.procs.stop())
            self.procs = self.client = None
            self.exit_codes = codes
            if old is not None:
                signal.signal(signal.SIGINT, old)
        return codes

    def __enter__(self) -> "GraphArchitecture":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    # -- one call = one batch of episodes -----------------------------------------------------------
    def _model_file(self, model: PCRNN, kind: str) -> str:
        if id(model) in self._files:
            return self._files[id(model)][1]
        base = self.visual if kind == "visual" else self.motor
        path = self.work_dir / f"{kind}_{len(self._files):04d}.npz"
        info = {"written_by": "pcaif graph experiment", "base_letters": list(base.letters)}
        save_model(path, ModelFile(model=model, kind=kind, letters=base.letters, arm=base.arm, info=info))
        self._files[id(model)] = (model, str(path))
        return str(path)

    def _set(self, node: str, values: dict) -> None:
        changed = {k: v for k, v in values.items() if self._current[node].get(k) != v}
        self.client.set_parameters(node, changed)
        self._current[node].update(changed)

    def __call__(self, visual: PCRNN, motor: PCRNN, arm: Arm, labels: np.ndarray, alpha_m: float = 0.0,
                 alpha_h_m: float = 0.0, alpha_h_v: float = 0.0, threshold: float = 0.0, scale: float = 1.0,
                 rotation: float = 0.0, perturbation: PerturbationConfig = PerturbationConfig(),
                 steps: int = 60, episodes: Optional[Sequence[int]] = None, offset: bool = False) -> Trace:
        from pcaif_graph.launcher import GraphError

        if self.client is None:
            raise RuntimeError("start() the graph before running episodes through it")
        expected = self.motor.arm.to_dict() if self.motor.arm else None
        if expected is not None and arm.config.to_dict() != expected:
            raise ValueError("the experiment's arm differs from the motor model's, which the graph's arm runs")
        labels = np.asarray(labels, dtype=int)
        index = _episode_indices(labels, episodes)
        settings = node_settings(alpha_m, alpha_h_m, alpha_h_v, threshold, scale, rotation, perturbation, steps, offset)
        settings["visual_pcrnn"]["model"] = self._model_file(visual, "visual")
        settings["motor_pcrnn"]["model"] = self._model_file(motor, "motor")
        for node, values in settings.items():
            self._set(node, values)
        out = []
        for label, idx in zip(labels, index):
            letter = self.visual.letters[label]
            r = self.client.run_episode(letter, idx, self.procs, timeout=self.episode_timeout)
            if not r.ok:
                raise GraphError(f"call {self.calls}, episode {idx} ('{letter}'): {r.reason}")
            if r.lost:
                raise GraphError(f"call {self.calls}, episode {idx} ('{letter}'): {r.lost} messages did not reach the "
                                 f"runner's listener ({r.lost_by_topic})")
            self.busy_seconds += r.wall_s
            self.steps += r.steps
            out.append({k: _as_trace_signal(k, r.signals[k]) for k in TRACE_KEYS})
            if self.progress is not None:
                self.progress.update(1)
        self.calls += 1
        self.episodes += len(out)
        return _stack(out, TRACE_KEYS)


class BagArchitecture:
    """``run_architecture`` answered from a bag recorded by :class:`GraphArchitecture`: call k
    returns the episodes the graph ran for call k, checked against the call: the same letters,
    episode indices and number of steps, and the nodes' run-time parameters in force at each
    episode (rebuilt from the ``parameters`` events the nodes announced on ``episode/status``)
    equal to the call's gains and perturbation."""

    def __init__(self, bag: Path, letters: Sequence[str]) -> None:
        from pcaif_bag.bagio import Bag, episodes
        from pcaif_bag.inspection import episode_series

        self.path = Path(bag)
        self.letters = tuple(letters)
        with Bag(self.path) as b:
            self.series = episode_series(b, TRACE_KEYS)
            begins = episodes(b)
            status = b.graph_topic("status", required=False)
            changes, begun_wall = [], {}
            for m in b.messages([status]) if status else ():
                ev = json.loads(b.deserialize(m).data)
                if ev.get("event") == "parameters":
                    changes.append((ev.get("wall_ns"), m.timestamp, ev["node"], ev["values"]))
                elif ev.get("event") == "begin" and "stamp0_ns" in ev:
                    begun_wall[int(ev["stamp0_ns"])] = ev.get("wall_ns")
        # Order changes against begins by the nodes' clocks when they made them: the arrival order
        # at the recorder, over different writers, can put a change just after the begin it caused.
        # Bags from before events carried wall_ns fall back to arrival times.
        begin_wall = [begun_wall.get(e.get("stamp0")) for e in begins]
        by_wall = all(w is not None for w in begin_wall) and all(c[0] is not None for c in changes)
        times = begin_wall if by_wall else [e["time"] for e in begins]
        self.ordering = "wall clock" if by_wall else "arrival"  # how settings were matched to episodes
        changes = sorted([(c[0] if by_wall else c[1], c[2], c[3]) for c in changes], key=lambda c: c[0])
        # the settings in force at each episode's begin
        state: dict[str, dict] = {}
        self.settings, k = [], 0
        for t in times:
            while k < len(changes) and changes[k][0] < t:
                state.setdefault(changes[k][1], {}).update(changes[k][2])
                k += 1
            self.settings.append({n: dict(v) for n, v in state.items()})
        self.next = 0
        self.calls = 0

    def __call__(self, visual: PCRNN, motor: PCRNN, arm: Arm, labels: np.ndarray, alpha_m: float = 0.0,
                 alpha_h_m: float = 0.0, alpha_h_v: float = 0.0, threshold: float = 0.0, scale: float = 1.0,
                 rotation: float = 0.0, perturbation: PerturbationConfig = PerturbationConfig(),
                 steps: int = 60, episodes: Optional[Sequence[int]] = None, offset: bool = False) -> Trace:
        from pcaif_bag.errors import BagError

        labels = np.asarray(labels, dtype=int)
        index = _episode_indices(labels, episodes)
        want_settings = node_settings(alpha_m, alpha_h_m, alpha_h_v, threshold, scale, rotation, perturbation, steps,
                                      offset)
        first = self.next
        block = self.series[first:first + len(labels)]
        if len(block) < len(labels):
            raise BagError(f"{self.path}: call {self.calls} needs {len(labels)} episodes, the bag has "
                           f"{len(block)} left (was it recorded by this experiment with these settings?)")
        out = []
        for j, (e, label, idx) in enumerate(zip(block, labels, index)):
            want = self.letters[label]
            if e.get("letter") != want or e.get("episode") != idx:
                raise BagError(f"{self.path}: call {self.calls}: expected episode {idx} '{want}', the bag has episode "
                               f"{e.get('episode')} '{e.get('letter')}'")
            had = self.settings[first + j]
            wrong = {f"{n}.{k}": (had.get(n, {}).get(k), v) for n, vals in want_settings.items()
                     for k, v in vals.items() if had.get(n, {}).get(k) != v}
            if wrong:
                raise BagError(f"{self.path}: call {self.calls}, episode {idx} '{want}' was recorded with other "
                               "settings (recorded, asked): " + ", ".join(f"{k} {a!r} vs {b!r}" for k, (a, b) in wrong.items()))
            missing = [k for k in TRACE_KEYS if k not in e or len(e[k]) != steps]
            if missing:
                raise BagError(f"{self.path}: episode {idx} '{want}' of call {self.calls}: topics "
                               f"{', '.join(missing)} do not have {steps} messages")
            out.append({k: _as_trace_signal(k, e[k]) for k in TRACE_KEYS})
        self.next += len(labels)
        self.calls += 1
        return _stack(out, TRACE_KEYS)

    def left_over(self) -> int:
        return len(self.series) - self.next


# -- comparing results ------------------------------------------------------------------------------------
_EMPTY = "<empty>"


def _leaves(x: Any, prefix: str = ""):
    """(path, value) of every leaf; empty containers are leaves too, arrays become lists."""
    if isinstance(x, np.ndarray):
        x = x.tolist()
    if isinstance(x, dict):
        if not x:
            yield prefix, (_EMPTY, "dict")
        for k in sorted(x, key=str):
            yield from _leaves(x[k], f"{prefix}.{k}" if prefix else str(k))
    elif isinstance(x, (list, tuple)):
        if not x:
            yield prefix, (_EMPTY, "list")
        for i, v in enumerate(x):
            yield from _leaves(v, f"{prefix}[{i}]")
    else:
        yield prefix, x


def _is_number(x: Any) -> bool:
    return isinstance(x, numbers.Real) and not isinstance(x, (bool, np.bool_))


def compare_numbers(a: dict, b: dict) -> dict:
    """Max |a − b| over the numeric leaves two results share, and the leaves that are missing on
    one side or differ in type or non-numeric value (booleans, strings, None, inf/NaN)."""
    missing = object()
    la, lb = dict(_leaves(a)), dict(_leaves(b))
    worst, where, mismatched = 0.0, None, []
    for key in sorted(set(la) | set(lb)):
        x, y = la.get(key, missing), lb.get(key, missing)
        if _is_number(x) and _is_number(y) and math.isfinite(x) and math.isfinite(y):
            d = abs(float(x) - float(y))
            if d > worst:
                worst, where = d, key
        elif x is missing or y is missing or type(x) is not type(y) and not (_is_number(x) and _is_number(y)):
            mismatched.append(key)
        elif _is_number(x) and _is_number(y):  # inf / NaN: equal only to themselves
            if not (x == y or (math.isnan(x) and math.isnan(y))):
                mismatched.append(key)
        elif x != y:
            mismatched.append(key)
    return {"max_abs_difference": worst, "at": where, "mismatched": mismatched, "leaves": len(la)}


def _progress(total: int, desc: str):
    from tqdm import tqdm

    import sys

    return tqdm(total=total, desc=desc, unit="episode", dynamic_ncols=True,
                mininterval=2.0 if sys.stderr.isatty() else 30.0)


def run_experiment_through_graph(name: str, ctx_factory: Callable[[Path], Any], out: Path, *,
                                 bag: Optional[Path] = None, tolerance: float = 1e-9, prefer_install: bool = True,
                                 domain_id: Optional[int] = None, log: Callable[[str], None] = print) -> dict:
    """Run experiment ``name`` in-process (``out/inprocess``), through the graph recording ``bag``
    (default ``out/graph/bag``; results in ``out/graph``) and from that bag (``out/from_bag``);
    write ``out/<name>_graph_check.json`` with the three numbers compared. ``ctx_factory(dir)``
    makes the experiment's Context writing into ``dir``."""
    from pcaif_core.cli import write_json
    from pcaif_core.experiments import run_experiment
    from pcaif_core.experiments.common import run_architecture

    if name not in GRAPH_EXPERIMENTS:
        raise ValueError(f"experiment {name!r} does not run through the graph; choose from {', '.join(GRAPH_EXPERIMENTS)}")
    out = Path(out)
    bag = Path(bag) if bag else out / "graph" / "bag"
    if bag.exists():
        raise FileExistsError(f"{bag}: exists already; the recorder never overwrites a bag")
    timings = {}
    t = time.perf_counter()
    ctx = ctx_factory(out / "inprocess")
    counted = []  # episodes per run_architecture call, for the progress of the other two passes

    def counting(*args, **kwargs):
        trace = run_architecture(*args, **kwargs)
        counted.append(int(trace["o_v"].shape[0]))
        return trace

    ctx.runner = counting
    inproc = run_experiment(name, ctx)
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
