"""``pcaif bag from-dataset``: letters of the Character Trajectories data set as a bag of
demonstrations, one episode per trajectory, in standard message types.

Per trajectory: an ``episode/start`` request (std_msgs/String ``"<letter> <episode>"``) followed by
its T target positions on ``visual/teacher`` (geometry_msgs/PointStamped, frame ``canvas``), one
per step, stamped step by step. Replayed with ``pcaif bag play BAG --lockstep`` into a graph whose
visual node takes its target from the teacher topic, each episode starts, and at every step the
demonstration arrives with the live step's stamp: the visual node learns the letters in the graph.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import StoragePlugin, Writer, WriterError

from pcaif_bag.errors import BagError
from pcaif_bag.typesupport import NS_PER_S, typestore
from pcaif_model.data import Preprocessing, load_character_trajectories, preprocess
from pcaif_ros.topics import FRAME_ID, resolve, topic

__all__ = ["dataset_trajectories", "write_demonstrations"]


def dataset_trajectories(letters: Sequence[str], data: str | None = None, per_letter: int = 20,
                         skip: int = 0, steps: int = 60) -> list[tuple[str, np.ndarray]]:
    """[(letter, (T, 2) positions)] in order: per letter, samples skip .. skip+per_letter−1 in
    file order (skip=0, per_letter=20: the notebook's training set)."""
    ds = load_character_trajectories(data)
    pre = Preprocessing(steps=steps)
    out: list[tuple[str, np.ndarray]] = []
    for c in letters:
        idx = np.flatnonzero(ds.letters == c)
        if idx.size == 0:
            raise BagError(f"letter {c!r} is not in {ds.path} (it has {''.join(ds.alphabet)})")
        sel = idx[skip: skip + per_letter]
        if sel.size < per_letter:
            raise BagError(f"{ds.path}: letter {c!r} has {idx.size} samples, fewer than {skip} + {per_letter}")
        out.extend((c, preprocess(ds.raw[i], pre)) for i in sel)
    return out


def _qos() -> list[Qos]:
    inf = QosTime(9223372036, 854775807)
    return [Qos(QosHistory.KEEP_LAST, 1000, QosReliability.RELIABLE, QosDurability.VOLATILE, inf, inf,
                QosLiveliness.AUTOMATIC, inf, False)]


def write_demonstrations(out: str | Path, trajectories: list[tuple[str, np.ndarray]], namespace: str = "/pcaif",
                         storage: str = "mcap", period: float = 0.01, start_time: float = 1.0,
                         custom: dict[str, str] | None = None) -> dict[str, int]:
    """Write the bag; returns {episodes, steps, messages}. Step t of episode e is stamped
    ``start_time + (e·(T+1) + t + 1)·period`` s; its start request is logged one period earlier."""
    out = Path(out)
    if out.exists():
        raise BagError(f"{out} exists already: refusing to overwrite a bag")
    if not trajectories:
        raise BagError("no trajectories to write")
    if not period > 0:
        raise BagError(f"the step period must be > 0, got {period}")
    store = typestore()
    String = store.types["std_msgs/msg/String"]
    PointStamped = store.types["geometry_msgs/msg/PointStamped"]
    Header = store.types["std_msgs/msg/Header"]
    Time = store.types["builtin_interfaces/msg/Time"]
    Point = store.types["geometry_msgs/msg/Point"]
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    if storage not in ("mcap", "sqlite3"):
        raise BagError(f"storage must be mcap or sqlite3, got {storage!r}")
    start_name = resolve(topic("start").name, namespace)
    teacher_name = resolve(topic("teacher").name, namespace)
    n = 0
    try:
        with Writer(out, version=9, storage_plugin=plugin) as w:
            c_start = w.add_connection(start_name, "std_msgs/msg/String", typestore=store, offered_qos_profiles=_qos())
            c_teach = w.add_connection(teacher_name, "geometry_msgs/msg/PointStamped", typestore=store,
                                       offered_qos_profiles=_qos())
            slot = 0
            for e, (letter, traj) in enumerate(trajectories):
                ns = int(round((start_time + slot * period) * NS_PER_S))
                w.write(c_start, ns, bytes(store.serialize_cdr(String(data=f"{letter} {e}"), "std_msgs/msg/String")))
                n += 1
                for t, (x, y) in enumerate(np.asarray(traj, dtype=float)):
                    ns = int(round((start_time + (slot + t + 1) * period) * NS_PER_S))
                    sec, nsec = divmod(ns, NS_PER_S)
                    msg = PointStamped(header=Header(stamp=Time(sec=sec, nanosec=nsec), frame_id=FRAME_ID),
                                       point=Point(x=float(x), y=float(y), z=0.0))
                    w.write(c_teach, ns, bytes(store.serialize_cdr(msg, "geometry_msgs/msg/PointStamped")))
                    n += 1
                slot += len(traj) + 1
            for k, v in (custom or {}).items():
                w.set_custom_data(str(k), str(v))
    except (OSError, WriterError) as exc:
        raise BagError(f"cannot write the bag {out}: {getattr(exc, 'strerror', None) or exc}") from None
    return {"episodes": len(trajectories), "steps": int(sum(len(t) for _, t in trajectories)), "messages": n}
