"""``pcaif bag export``: one CSV or NPZ file per topic, with every message flattened into columns
(nested fields joined with '.', array items as name[i]), and an ``index.json``."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import numpy as np

from pcaif_bag.bagio import Bag
from pcaif_bag.errors import BagError
from pcaif_bag.typesupport import NS_PER_S

__all__ = ["export_bag", "flatten"]


def flatten(msg: Any, prefix: str = "") -> dict[str, Any]:
    """Columns of one message: nested fields joined with '.', array items as name[i]."""
    out: dict[str, Any] = {}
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


def export_bag(path: str | Path, out: str | Path, fmt: str = "csv",
               topics: list[str] | None = None) -> dict[str, dict[str, Any]]:
    """One file per topic (``<topic with / as __>.csv`` or ``.npz``) plus ``index.json``."""
    if fmt not in ("csv", "npz"):
        raise BagError(f"export format must be csv or npz, got {fmt!r}")
    out = Path(out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise BagError(f"{out} exists and is not an empty directory: refusing to overwrite")
    with Bag(path) as bag:
        chosen = topics or list(bag.topics)
        rows: dict[str, list[dict[str, Any]]] = {t: [] for t in chosen}
        for m in bag.messages(chosen):
            rows[m.topic].append({"timestamp_ns": m.timestamp, **flatten(bag.deserialize(m))})
        types = bag.topics
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BagError(f"cannot create {out}: {exc.strerror or exc}") from None
    index: dict[str, dict[str, Any]] = {}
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


def _csv_value(v: object) -> object:

    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)  # round-trips exactly
    return v
