"""An :class:`~pcaif_model.settings.EpisodeBatchRunner` through the live four-node graph:
:class:`GraphArchitecture` (see :mod:`pcaif_graph.experiment`)."""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from pcaif_graph.client import GraphClient
from pcaif_graph.episode_signals import (
    RECORDED_KEYS,
    TRACE_KEYS,
    as_trace_signal,
    episode_indices,
    node_settings,
    stack_episodes,
)
from pcaif_graph.namespace_guard import DISCOVERY_WAIT, refuse_if_in_use
from pcaif_graph.processes import GraphError, GraphProcesses
from pcaif_graph.recording import start_recorder
from pcaif_graph.writer import LetterWriter, start_episode_server
from pcaif_model.arm import Arm
from pcaif_model.episode import Trace
from pcaif_model.models import ModelFile, save_model
from pcaif_model.pcrnn import PCRNN
from pcaif_model.settings import EpisodeSettings
from pcaif_ros import topics

__all__ = ["GraphArchitecture"]


class GraphArchitecture:
    """Batches of episodes through the live four-node graph (see the module docstring).

    ``visual`` / ``motor``: the experiment's model files (their letters and arm); PC-RNNs the
    experiment passes that are not these (e.g. impaired copies) are written to ``work_dir`` and
    loaded by the node through its ``model`` parameter."""

    def __init__(self, visual: ModelFile, motor: ModelFile, work_dir: Path, bag: Path | None = None,
                 namespace: str = topics.DEFAULT_NAMESPACE, prefer_install: bool = True,
                 domain_id: int | None = None, episode_timeout: float = 60.0,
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
        self._current: dict[str, dict[str, Any]] = {}
        self.procs: GraphProcesses | None = None
        self.client: GraphClient | None = None
        self.calls = 0
        self.episodes = 0
        self.steps = 0
        self.busy_seconds = 0.0
        self.exit_codes: dict[str, int | None] = {}
        self.progress = None  # a tqdm bar counting episodes, if set

    # -- graph lifetime ---------------------------------------------------------------------------
    def start(self) -> GraphArchitecture:
        os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        vfile = self._model_file(self.visual.model, "visual")
        mfile = self._model_file(self.motor.model, "motor")
        arm = {k: ([float(x) for x in v] if isinstance(v, (list, tuple)) else float(v))
               for k, v in (self.motor.arm.to_dict().items() if self.motor.arm else ())}
        timeout = {"timeout": 10.0}  # a loaded machine is slow, not broken
        params: dict[str, dict[str, Any]] = {"visual_pcrnn": {"model": vfile, "mode": "predict", "alpha_h": 0.0, "publish_markers": False,
                                   **timeout},
                  "motor_pcrnn": {"model": mfile, "alpha_h": 0.0, **timeout},
                  "aif_controller": {"alpha_m": 0.0, **arm, "timeout": 8.0},
                  "arm_sim": {"publish_markers": False, **arm, **timeout}}
        procs = self.procs = GraphProcesses(params, namespace=self.namespace, log_dir=self.work_dir / "logs",
                                            prefer_install=self.prefer_install, domain_id=self.domain_id)
        try:
            client = self.client = GraphClient(self.namespace, listen=TRACE_KEYS, domain_id=self.domain_id,
                                               run_id=procs.run_id)
            procs.hold(refuse_if_in_use(client, DISCOVERY_WAIT, holder="pcaif graph experiment"))
            procs.start()
            client.wait_for_graph(procs, 60.0)
            # episodes are goals of the write action, as with pcaif graph run (the server publishes the
            # starts, which the bag records for the replay)
            start_episode_server(procs, client, "".join(self.visual.letters), self.prefer_install)
            client.writer = LetterWriter(client)
            client.writer.wait_ready(procs, 60.0)
            if self.bag is not None:
                start_recorder(procs, client, str(self.bag), self.namespace, self.prefer_install,
                               keys=RECORDED_KEYS)
            self._current = {n: dict(v) for n, v in params.items()}
            for node, values in node_settings(EpisodeSettings()).items():  # the complete starting point, into the bag's status
                client.set_parameters(node, values)
                self._current[node].update(values)
        except BaseException:
            self.stop()  # a graph that did not come up is not left running
            raise
        self.log(f"graph up ({', '.join(f'{n} from {w}' for n, w in procs.where.items())}), logs in "
                 f"{procs.log_dir}" + (f", recording to {self.bag}" if self.bag else ""))
        return self

    def stop(self) -> dict[str, int | None]:
        """Stop the nodes, then the recorder (the bag is finalised); their exit codes."""
        codes: dict[str, int | None] = {}
        if self.procs is None:
            return codes

        try:
            if self.client is not None:
                self.client.close()
        finally:
            codes.update(self.procs.stop())  # (a second Ctrl-C meanwhile is ignored; then the lease goes)
            self.procs = self.client = None
            self.exit_codes = codes
        return codes

    def __enter__(self) -> GraphArchitecture:
        return self.start()

    def __exit__(self, *exc: object) -> None:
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

    def _set(self, node: str, values: Mapping[str, Any]) -> None:
        changed = {k: v for k, v in values.items() if self._current[node].get(k) != v}
        assert self.client is not None, "the graph is not started"
        self.client.set_parameters(node, changed)
        self._current[node].update(changed)

    def run(self, visual: PCRNN, motor: PCRNN, arm: Arm, labels: np.ndarray, settings: EpisodeSettings,
            episodes: Sequence[int] | None = None) -> Trace:
        if self.client is None:
            raise RuntimeError("start() the graph before running episodes through it")
        expected = self.motor.arm.to_dict() if self.motor.arm else None
        if expected is not None and arm.config.to_dict() != expected:
            raise ValueError("the experiment's arm differs from the motor model's, which the graph's arm runs")
        labels = np.asarray(labels, dtype=int)
        index = episode_indices(labels, episodes)
        params = node_settings(settings)
        params["visual_pcrnn"]["model"] = self._model_file(visual, "visual")
        params["motor_pcrnn"]["model"] = self._model_file(motor, "motor")
        for node, values in params.items():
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
            out.append({k: as_trace_signal(k, r.signals[k]) for k in TRACE_KEYS})
            if self.progress is not None:
                self.progress.update(1)
        self.calls += 1
        self.episodes += len(out)
        return stack_episodes(out, TRACE_KEYS)
