"""``pcaif bag info``, ``export`` and ``plot``; :func:`episode_series` turns a graph bag back into
per-episode arrays (what the tests compare and the plots draw)."""

from __future__ import annotations

import bisect
import csv
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from pcaif_bag.bagio import Bag, episodes
from pcaif_bag.cdr import stamp_and_values
from pcaif_bag.errors import BagError
from pcaif_bag.typesupport import NS_PER_S
from pcaif_ros.status import StatusError, StatusEvent, StatusMessage

__all__ = ["bag_info", "format_info", "episode_series", "flatten", "export_bag", "plot_bag", "values_of"]


# -- info ---------------------------------------------------------------------------------------------
def bag_info(path: str | Path, verify: bool = True) -> dict:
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


def episode_ends(bag: Bag) -> dict[tuple, str]:
    """How each episode of the bag ended, by (episode, run id), from the arm's events on
    ``episode/status``: "complete" (its ``done``) or "aborted: <reason>"; an episode with neither
    was interrupted (the recording stopped within it). {} when the bag has no status topic."""
    name = bag.graph_topic("status", None, required=False)
    if name is None:
        return {}
    out: dict[tuple, str] = {}
    for m in bag.messages([name]):
        try:
            ev = StatusMessage.from_json(bag.deserialize(m).data)
        except StatusError:
            continue
        if ev.node == "arm_sim" and ev.event in (StatusEvent.DONE, StatusEvent.ABORTED):
            out[(ev.episode, ev.run_id)] = "complete" if ev.event is StatusEvent.DONE else f"aborted: {ev['reason']}"
    return out


def _unfinished(eps: list[dict]) -> str:
    n = {k: sum(str(e.get("state", "")).startswith(k) for e in eps) for k in ("interrupted", "aborted")}
    parts = [f"{v} {k}" for k, v in n.items() if v]
    return f" ({', '.join(parts)})" if parts else ""


def format_info(info: dict) -> str:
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
def values_of(msg) -> np.ndarray:
    """The numbers a graph message carries: (x, y) of a PointStamped, ``position`` of a JointState."""
    t = msg.__msgtype__
    if t == "geometry_msgs/msg/PointStamped":
        return np.array([msg.point.x, msg.point.y])
    if t == "sensor_msgs/msg/JointState":
        return np.asarray(msg.position, dtype=float)
    raise BagError(f"no numeric values defined for {t}")


def _stamp(msg) -> int:
    return int(msg.header.stamp.sec) * NS_PER_S + int(msg.header.stamp.nanosec)


def episode_series(bag: Bag, keys, namespace: str | None = None) -> list[dict]:
    """Per recorded episode: {episode, letter, stamps, <key>: (T, k) array} for the graph topic
    keys asked for (keys absent from the bag are left out). Messages are assigned to episodes by
    header stamp (the arm's ``stamp0`` of each ``episode/begin``), or by log time when the bag has
    no begin announcements."""
    eps = episodes(bag, namespace)
    if not eps:
        raise BagError(f"{bag.path}: no episodes found (no episode/begin or episode/start messages)")
    by_stamp = all("stamp0" in e for e in eps)
    bounds = [int(e["stamp0"]) if by_stamp else int(e["time"]) for e in eps]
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
        if i < 0:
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


# -- export -----------------------------------------------------------------------------------------------
def flatten(msg, prefix: str = "") -> dict:
    """Columns of one message: nested fields joined with '.', array items as name[i]."""
    out: dict = {}
    fields = getattr(msg, "__dataclass_fields__", None)
    if fields is None:
        out[prefix or "value"] = msg
        return out
    for name in fields:
        if name == "__msgtype__":
            continue
        v = getattr(msg, name)
        key = f"{prefix}{name}"
        if hasattr(v, "__dataclass_fields__"):
            out.update(flatten(v, key + "."))
        elif isinstance(v, np.ndarray):
            for i, x in enumerate(v.reshape(-1)):
                out[f"{key}[{i}]"] = x.item()
        elif isinstance(v, (list, tuple)):
            for i, x in enumerate(v):
                if hasattr(x, "__dataclass_fields__"):
                    out.update(flatten(x, f"{key}[{i}]."))
                else:
                    out[f"{key}[{i}]"] = x
        else:
            out[key] = v
    if "header.stamp.sec" in out:
        out = {"stamp_ns": int(out["header.stamp.sec"]) * NS_PER_S + int(out["header.stamp.nanosec"]), **out}
    return out


def _safe_name(topic: str) -> str:
    return topic.strip("/").replace("/", "__") or "root"


def export_bag(path: str | Path, out: str | Path, fmt: str = "csv", topics: list[str] | None = None) -> dict:
    """One file per topic (``<topic with / as __>.csv`` or ``.npz``) plus ``index.json``."""
    if fmt not in ("csv", "npz"):
        raise BagError(f"export format must be csv or npz, got {fmt!r}")
    out = Path(out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise BagError(f"{out} exists and is not an empty directory: refusing to overwrite")
    with Bag(path) as bag:
        chosen = topics or list(bag.topics)
        rows: dict[str, list[dict]] = {t: [] for t in chosen}
        for m in bag.messages(chosen):
            rows[m.topic].append({"timestamp_ns": m.timestamp, **flatten(bag.deserialize(m))})
        types = bag.topics
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BagError(f"cannot create {out}: {exc.strerror or exc}") from None
    index = {}
    for t, rs in rows.items():
        cols: dict[str, None] = {}
        for r in rs:
            for c in r:
                cols.setdefault(c, None)
        columns = list(cols)
        fname = _safe_name(t) + "." + fmt
        if fmt == "csv":
            with (out / fname).open("w", newline="") as f:
                w = csv.writer(f)
                w.writerow(columns)
                for r in rs:
                    w.writerow([_csv_value(r.get(c)) for c in columns])
        else:
            arrays: dict[str, Any] = {}  # np.savez(**arrays): Any, as savez has keyword parameters too
            for c in columns:
                vals = [r.get(c) for r in rs]
                if all(isinstance(v, (bool, int, float, np.number)) or v is None for v in vals) and \
                        any(v is not None for v in vals):
                    if all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) for v in vals):
                        arrays[c] = np.asarray(vals, dtype=np.int64)
                    else:
                        arrays[c] = np.asarray([np.nan if v is None else float(v) for v in vals])
                else:
                    arrays[c] = np.asarray(["" if v is None else str(v) for v in vals])
            np.savez(out / fname, **arrays)
        index[t] = {"file": fname, "type": types[t], "messages": len(rs), "columns": columns}
    (out / "index.json").write_text(json.dumps({"bag": str(path), "format": fmt, "topics": index}, indent=2) + "\n")
    return index


def _csv_value(v):
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)  # round-trips exactly
    return v


# -- plot -------------------------------------------------------------------------------------------------
def plot_bag(path: str | Path, out: str | Path, namespace: str | None = None) -> Path:
    """What the arm wrote (pen) against the visual prediction (oᵛ, and the controller's goal T(oᵛ)
    when recorded), one panel per episode, and the error topics over time."""
    import matplotlib  # lazy: matplotlib only for plots

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # lazy: matplotlib only for plots

    keys = ("pen", "o_v", "goal", "teacher", "error_sq", "eps_v", "eps_m")
    with Bag(path) as bag:
        eps = episode_series(bag, keys, namespace)
    traj = [e for e in eps if any(k in e and e[k].size for k in ("pen", "o_v", "teacher"))]
    if not traj:
        raise BagError(f"{path}: no pen, visual prediction or teacher trajectory to plot")
    n = len(traj)
    cols = min(n, 6)
    rows_traj = math.ceil(n / cols)
    err_keys = [k for k in ("error_sq", "eps_v", "eps_m") if any(k in e and e[k].size for e in eps)]
    fig = plt.figure(figsize=(2.6 * cols, 2.6 * rows_traj + (2.4 if err_keys else 0)), constrained_layout=True)
    gs = fig.add_gridspec(rows_traj + (1 if err_keys else 0), cols)
    # (label, color, line style, width, marker): oᵛ and the goal often overlap; a wide pale band
    # under a thin dotted line with points keeps both visible
    styles = {"o_v": ("oᵛ visual prediction", "tab:blue", "-", 4.0, "", 0.35),
              "goal": ("T(oᵛ) goal", "darkgreen", ":", 1.4, "o", 1.0),
              "teacher": ("demonstration", "tab:gray", "-", 1.5, "", 1.0),
              "pen": ("pen (what the arm wrote)", "tab:red", "-", 1.5, "", 1.0)}
    for i, e in enumerate(traj):
        ax = fig.add_subplot(gs[i // cols, i % cols])
        for k in ("teacher", "o_v", "goal", "pen"):
            if k in e and e[k].size:
                label, color, ls, lw, marker, alpha = styles[k]
                ax.plot(e[k][:, 0], e[k][:, 1], ls=ls, color=color, lw=lw, marker=marker, ms=2.5, markevery=4,
                        alpha=alpha, label=label if i == 0 else None)
        ax.set_title(f"{e.get('letter')} (episode {e.get('episode')})", fontsize=9)
        ax.set_aspect("equal", adjustable="datalim")
        ax.tick_params(labelsize=7)
        ax.set_xlabel("x (canvas units)", fontsize=7)
        if i % cols == 0:
            ax.set_ylabel("y (canvas units)", fontsize=7)
    if traj:
        fig.legend(loc="outside upper center", ncol=4, fontsize=8)
    if err_keys:
        ax = fig.add_subplot(gs[rows_traj, :])
        offset = 0
        labels = {"error_sq": "‖e‖² sensory error", "eps_v": "‖εᵛ‖ visual error", "eps_m": "‖εᵐ‖ motor error"}
        colors = {"error_sq": "tab:purple", "eps_v": "tab:blue", "eps_m": "tab:orange"}
        for j, e in enumerate(eps):
            T = max((e[k].shape[0] for k in err_keys if k in e), default=0)
            for k in err_keys:
                if k in e and e[k].size:
                    v = e[k][:, 0] if k == "error_sq" else np.linalg.norm(e[k], axis=1)
                    ax.plot(offset + np.arange(len(v)), v, color=colors[k], lw=1, label=labels[k] if j == 0 else None)
            if j:
                ax.axvline(offset - 0.5, color="0.8", lw=0.8)
            ax.text(offset + T / 2, 1.0, str(e.get("letter")), transform=ax.get_xaxis_transform(),
                    ha="center", va="bottom", fontsize=8)
            offset += T
        ax.set_yscale("log")
        ax.set_xlabel("step (episodes one after the other)")
        ax.set_ylabel("error (log scale)")
        ax.legend(fontsize=8, loc="upper right")
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
