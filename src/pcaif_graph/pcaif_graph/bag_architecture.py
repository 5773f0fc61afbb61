"""An :class:`~pcaif_model.settings.EpisodeBatchRunner` answered from a bag the graph recorded:
:class:`BagArchitecture` (see :mod:`pcaif_graph.experiment`)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from pcaif_bag.bagio import Bag, episodes
from pcaif_bag.errors import BagError
from pcaif_bag.inspection import episode_series
from pcaif_graph.episode_signals import (
    TRACE_KEYS,
    as_trace_signal,
    episode_indices,
    node_settings,
    stack_episodes,
)
from pcaif_model.arm import Arm
from pcaif_model.episode import Trace
from pcaif_model.pcrnn import PCRNN
from pcaif_model.settings import EpisodeSettings
from pcaif_ros.status import StatusError, StatusEvent, StatusMessage

__all__ = ["BagArchitecture"]


class BagArchitecture:
    """Batches of episodes answered from a bag recorded by :class:`GraphArchitecture`: call k
    returns the episodes the graph ran for call k, checked against the call: the same letters,
    episode indices and number of steps, and the nodes' run-time parameters in force at each
    episode (rebuilt from the ``parameters`` events the nodes announced on ``episode/status``)
    equal to the call's gains and perturbation."""

    def __init__(self, bag: Path, letters: Sequence[str]) -> None:
        self.path = Path(bag)
        self.letters = tuple(letters)
        with Bag(self.path) as b:
            self.series = episode_series(b, TRACE_KEYS)
            begins = episodes(b)
            status = b.graph_topic("status", required=False)
            # (wall_ns, bag time, node, values) of each parameter change; begin stamp -> wall_ns
            changes: list[tuple[Any, int, str, dict[str, Any]]] = []
            begun_wall: dict[Any, Any] = {}
            for m in b.messages([status]) if status else ():
                try:
                    ev = StatusMessage.from_json(b.deserialize(m).data)
                except StatusError as exc:
                    raise BagError(f"{self.path}: message {m.index} on {status}: {exc}") from None
                if ev.event is StatusEvent.PARAMETERS:
                    changes.append((ev.wall_ns, m.timestamp, ev.node, ev["values"]))
                elif ev.event is StatusEvent.BEGIN and "stamp0_ns" in ev:
                    begun_wall[int(ev["stamp0_ns"])] = ev.wall_ns
        # Order changes against begins by the nodes' clocks when they made them: the arrival order
        # at the recorder, over different writers, can put a change just after the begin it caused.
        # Bags from before events carried wall_ns fall back to arrival times.
        begin_wall: list[Any] = [begun_wall.get(e.get("stamp0")) for e in begins]
        by_wall = all(w is not None for w in begin_wall) and all(c[0] is not None for c in changes)
        times = begin_wall if by_wall else [e["time"] for e in begins]
        self.ordering = "wall clock" if by_wall else "arrival"  # how settings were matched to episodes
        ordered = sorted([(c[0] if by_wall else c[1], c[2], c[3]) for c in changes], key=lambda c: c[0])
        # the settings in force at each episode's begin
        state: dict[str, dict[str, Any]] = {}
        self.settings, k = [], 0
        for t in times:
            while k < len(ordered) and ordered[k][0] < t:
                state.setdefault(ordered[k][1], {}).update(ordered[k][2])
                k += 1
            self.settings.append({n: dict(v) for n, v in state.items()})
        self.next = 0
        self.calls = 0

    def run(self, visual: PCRNN, motor: PCRNN, arm: Arm, labels: np.ndarray, settings: EpisodeSettings,
            episodes: Sequence[int] | None = None) -> Trace:
        labels = np.asarray(labels, dtype=int)
        index = episode_indices(labels, episodes)
        want_settings = node_settings(settings)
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
            missing = [k for k in TRACE_KEYS if k not in e or len(e[k]) != settings.steps]
            if missing:
                raise BagError(f"{self.path}: episode {idx} '{want}' of call {self.calls}: topics "
                               f"{', '.join(missing)} do not have {settings.steps} messages")
            out.append({k: as_trace_signal(k, e[k]) for k in TRACE_KEYS})
        self.next += len(labels)
        self.calls += 1
        return stack_episodes(out, TRACE_KEYS)

    def left_over(self) -> int:
        return len(self.series) - self.next
