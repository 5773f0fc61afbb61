"""``pcaif bag info``; :func:`episode_series` turns a graph bag back into per-episode arrays (what
the tests compare and the plots draw). ``pcaif bag export`` is :mod:`pcaif_bag.export`, ``pcaif bag
plot`` :mod:`pcaif_bag.bag_plot`."""

from __future__ import annotations

import bisect
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from pcaif_bag.bagio import Bag, episodes
from pcaif_bag.cdr import stamp_and_values
from pcaif_bag.errors import BagError
from pcaif_bag.typesupport import NS_PER_S
from pcaif_ros.status import StatusError, StatusEvent, StatusMessage

__all__ = ["bag_info", "format_info", "episode_series", "values_of"]


# -- info ---------------------------------------------------------------------------------------------
def bag_info(path: str | Path, verify: bool = True) -> dict[str, Any]:
    with Bag(path) as bag:
        counts = bag.verify() if verify else bag.counts()
        topics = []
        dur_s = bag.duration / NS_PER_S
        for name, typ in sorted(bag.topics.items()):
            n = counts.get(name, 0)
            qos = bag.offered_qos(name)
            topics.append({
                "topic": name, "type": typ, "count": n,
                "rate_hz": (n - 1) / dur_s if dur_s > 0 and n > 1 else None,
                "qos": [f"{q.reliability.name.lower()}/{q.durability.name.lower()}" for q in qos],
            })
        try:
            eps = episodes(bag) if bag.namespaces() else []
            ends = episode_ends(bag) if eps else {}
        except BagError:
            eps, ends = [], {}
        for e in eps:
            e["state"] = ends.get((e.get("episode"), e.get("run_id", "")), "interrupted" if ends else None)
        letters = sorted({str(e.get("letter")) for e in eps if e.get("letter") is not None})
        return {
            "path": str(bag.path), "storage": bag.storage, "files": [str(f) for f in bag.files],
            "size_bytes": sum(f.stat().st_size for f in bag.files),
            "messages": sum(counts.values()), "start_ns": bag.start_time, "duration_s": dur_s,
            "topics": topics, "namespaces": bag.namespaces(),
            "episodes": [{k: e.get(k) for k in ("episode", "letter", "steps", "state") if e.get(k) is not None}
                         for e in eps],
            "letters": letters, "verified": verify, "custom_data": bag.custom_data,
        }


def episode_ends(bag: Bag) -> dict[tuple[int | None, str], str]:
    """How each episode of the bag ended, by (episode, run id), from the arm's events on
    ``episode/status``: "complete" (its ``done``) or "aborted: <reason>"; an episode with neither
    was interrupted (the recording stopped within it). {} when the bag has no status topic."""
    name = bag.graph_topic("status", None, required=False)
    if name is None:
        return {}
    out: dict[tuple[int | None, str], str] = {}
    for m in bag.messages([name]):
        try:
            ev = StatusMessage.from_json(bag.deserialize(m).data)
        except StatusError:
            continue
        if ev.node == "arm_sim" and ev.event in (StatusEvent.DONE, StatusEvent.ABORTED):
            out[(ev.episode, ev.run_id)] = "complete" if ev.event is StatusEvent.DONE else f"aborted: {ev['reason']}"
    return out


def _unfinished(eps: list[dict[str, Any]]) -> str:
    n = {k: sum(str(e.get("state", "")).startswith(k) for e in eps) for k in ("interrupted", "aborted")}
    parts = [f"{v} {k}" for k, v in n.items() if v]
    return f" ({', '.join(parts)})" if parts else ""


def format_info(info: dict[str, Any]) -> str:
    lines = [
        f"bag:       {info['path']}",
        f"storage:   {info['storage']} ({', '.join(Path(f).name for f in info['files'])}, {info['size_bytes']} bytes)",
        f"messages:  {info['messages']}" + (" (all read and deserialised)" if info["verified"] else ""),
        f"duration:  {info['duration_s']:.3f} s",
        f"episodes:  {len(info['episodes'])}" + _unfinished(info["episodes"])
        + (f"  letters: {','.join(info['letters'])}" if info["letters"] else ""),
    ]
    if info["episodes"]:
        seq = " ".join(f"{e.get('letter')}" + (f" ({e['state']})" if e.get("state") not in (None, "complete") else "")
                       for e in info["episodes"])
        lines.append(f"           order: {seq}")
    lines.append(f"topics:    {len(info['topics'])}")
    w = max([len(t["topic"]) for t in info["topics"]] + [5])
    wt = max([len(t["type"]) for t in info["topics"]] + [4])
    for t in info["topics"]:
        rate = f"{t['rate_hz']:9.1f} Hz" if t["rate_hz"] else " " * 12
        lines.append(f"  {t['topic']:<{w}}  {t['type']:<{wt}}  {t['count']:>8}  {rate}  {','.join(sorted(set(t['qos'])))}")
    return "\n".join(lines)


# -- values ----------------------------------------------------------------------------------------------
def values_of(msg: Any) -> np.ndarray:
    """The numbers a graph message carries: (x, y) of a PointStamped, ``position`` of a JointState."""
    t = msg.__msgtype__
    if t == "geometry_msgs/msg/PointStamped":
        return np.array([msg.point.x, msg.point.y])
    if t == "sensor_msgs/msg/JointState":
        return np.asarray(msg.position, dtype=float)
    raise BagError(f"no numeric values defined for {t}")


def _stamp(msg: Any) -> int:
    return int(msg.header.stamp.sec) * NS_PER_S + int(msg.header.stamp.nanosec)


def episode_series(bag: Bag, keys: Iterable[str], namespace: str | None = None) -> list[dict[str, Any]]:
    """Per recorded episode: {episode, letter, stamps, <key>: (T, k) array} for the graph topic
    keys asked for (keys absent from the bag are left out). Messages are assigned to episodes by
    header stamp (the arm's ``stamp0`` of each ``episode/begin``, up to its last step), or by log
    time when the bag has no begin announcements."""
    eps = episodes(bag, namespace)
    if not eps:
        raise BagError(f"{bag.path}: no episodes found (no episode/begin or episode/start messages)")
    by_stamp = all("stamp0" in e for e in eps)
    bounds = [int(e["stamp0"]) if by_stamp else int(e["time"]) for e in eps]
    # an announced episode's steps are stamped stamp0 + t·dt, t < steps: what lies outside (the arm's
    # rest state before an episode, stamped one step before its first) belongs to no episode's series
    ends = [int(e["stamp0"]) + int(e["steps"]) * int(e["dt_ns"]) if by_stamp and "dt_ns" in e and "steps" in e
            else None for e in eps]
    names = {}
    for k in keys:
        name = bag.graph_topic(k, namespace, required=False)
        if name is not None:
            names[name] = k
    if not names:
        raise BagError(f"{bag.path}: none of the topics {list(keys)} is in the bag")
    out: list[dict[str, Any]] = [{"episode": e.get("episode"), "letter": e.get("letter"), "_rows": {k: [] for k in names.values()},
            "_stamps": {k: [] for k in names.values()}} for e in eps]
    for m in bag.messages(list(names)):
        fast = stamp_and_values(m.data, m.msgtype)
        if fast is None:
            msg = bag.deserialize(m)
            fast = _stamp(msg), values_of(msg)
        stamp, values = fast
        i = bisect.bisect_right(bounds, stamp if by_stamp else m.timestamp) - 1
        end = ends[i] if i >= 0 else None
        if i < 0 or (end is not None and stamp >= end):
            continue
        k = names[m.topic]
        out[i]["_rows"][k].append(values)
        out[i]["_stamps"][k].append(stamp)
    for e in out:
        rows, stamps = e.pop("_rows"), e.pop("_stamps")
        for k, r in rows.items():
            order = np.argsort(stamps[k], kind="stable")
            e[k] = np.asarray([r[j] for j in order]) if r else np.zeros((0, 0))
            e.setdefault("stamps", np.asarray(sorted(stamps[k]), dtype=np.int64))
    return out
