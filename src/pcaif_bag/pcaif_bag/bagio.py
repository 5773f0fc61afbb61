"""Reading bags with checks: every problem is a :class:`BagError` naming the file and the problem.

:func:`open_bag` checks the directory, ``metadata.yaml``, each storage file (an MCAP file must
start and end with the MCAP magic: a recording that was killed and never finalised has no
footer), and that every message type is known (from the type store, the bag's own stored
definitions or an installed interface package). :class:`Bag` then iterates messages, wrapping
any storage failure in a :class:`BagError`, and deserialises them with clear errors.

The graph's topics are found by their relative names (``pcaif_ros.topics``) under whatever
namespace the bag was recorded with (:meth:`Bag.graph_topic`).
"""

from __future__ import annotations

import contextlib
import json
import struct
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import yaml
from rosbags.interfaces import ConnectionExtRosbag2, Qos
from rosbags.rosbag2 import Reader

from pcaif_bag.errors import BagError
from pcaif_bag.mcap_check import find_damage
from pcaif_bag.typesupport import ensure_type, typestore
from pcaif_ros.episodes import StartRequest
from pcaif_ros.topics import TOPICS, resolve, topic

__all__ = ["Bag", "open_bag", "BagMessage", "MCAP_MAGIC"]

MCAP_MAGIC = b"\x89MCAP0\r\n"


@dataclass
class BagMessage:
    topic: str
    msgtype: str
    timestamp: int  # ns (the bag's log time)
    data: bytes | memoryview
    index: int  # position in the bag's time order


def _check_storage_file(path: Path) -> None:
    if not path.is_file():
        raise BagError(f"{path}: storage file listed in metadata.yaml is missing")
    size = path.stat().st_size
    if path.suffix == ".mcap":
        with path.open("rb") as f:
            head = f.read(len(MCAP_MAGIC))
            if head != MCAP_MAGIC:
                raise BagError(f"{path}: not an MCAP file (bad magic {head!r})")
            if size < 2 * len(MCAP_MAGIC) + 9 + 20:
                raise BagError(f"{path}: truncated MCAP file ({size} bytes, no footer)")
            f.seek(size - len(MCAP_MAGIC))
            if f.read() != MCAP_MAGIC:
                raise BagError(f"{path}: truncated MCAP file ({size} bytes): it ends without the MCAP footer "
                               "(was the recording killed before it was finalised?)")
    elif path.suffix in (".db3", ".sqlite3", ".db"):
        with path.open("rb") as f:
            head = f.read(16)
        if head != b"SQLite format 3\x00":
            raise BagError(f"{path}: not an SQLite database (bad header {head!r})")
        if size % 512:
            raise BagError(f"{path}: truncated SQLite database ({size} bytes, not a whole number of pages)")


class Bag:
    """An opened, checked bag. Use as a context manager or call :meth:`close`."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        if not self.path.exists():
            raise BagError(f"{self.path}: no such bag")
        if not self.path.is_dir():
            raise BagError(f"{self.path}: a rosbag2 bag is a directory with metadata.yaml")
        meta = self.path / "metadata.yaml"
        if not meta.is_file():
            raise BagError(f"{meta}: missing: not a rosbag2 bag, or a recording that was never finalised")
        try:
            doc = yaml.safe_load(meta.read_text())
            self.metadata = doc["rosbag2_bagfile_information"]
            rel = list(self.metadata["relative_file_paths"])
        except Exception as exc:  # YAML errors, missing keys, a binary file  # noqa: BLE001
            raise BagError(f"{meta}: not a valid rosbag2 metadata file: {_reason(exc)}") from None
        self.files = [self.path / p for p in rel]
        if not self.files:
            raise BagError(f"{meta}: lists no storage files")
        for f in self.files:
            _check_storage_file(f)
        try:
            self.reader = Reader(self.path)
            self.reader.open()
        except Exception as exc:  # rosbags raises many kinds: each becomes a BagError naming the file  # noqa: BLE001
            raise BagError(f"{self._where()}: cannot be opened: {_reason(exc)}") from None
        self.connections = list(self.reader.connections)
        for c in self.connections:
            fmt = "idl" if getattr(c.msgdef, "format", None) is not None and c.msgdef.format.name == "IDL" else "msg"
            ensure_type(c.msgtype, c.msgdef.data if c.msgdef else None, fmt, where=f"{self._where()}: topic {c.topic}: ")
        self.typestore = typestore()

    def _where(self) -> str:
        return str(self.files[0]) if len(self.files) == 1 else str(self.path)

    # -- description ---------------------------------------------------------------------------
    @property
    def topics(self) -> dict[str, str]:
        """topic -> type."""
        return {c.topic: c.msgtype for c in self.connections}

    def counts(self) -> dict[str, int]:
        """Message counts per topic, from the metadata."""
        out: dict[str, int] = {}
        for c in self.connections:
            out[c.topic] = out.get(c.topic, 0) + int(c.msgcount)
        return out

    @property
    def message_count(self) -> int:
        return int(self.reader.message_count)

    @property
    def start_time(self) -> int:
        return int(self.reader.start_time) if self.message_count else 0

    @property
    def duration(self) -> int:
        return int(self.reader.duration) if self.message_count else 0

    @property
    def storage(self) -> str:
        return str(self.metadata.get("storage_identifier", ""))

    @property
    def custom_data(self) -> dict[str, str]:
        return dict(self.metadata.get("custom_data") or {})

    def offered_qos(self, topic: str) -> list[Qos]:
        for c in self.connections:
            if c.topic == topic:
                return list(cast(ConnectionExtRosbag2, c.ext).offered_qos_profiles)  # a rosbag2 bag
        return []

    # -- the graph's topics ----------------------------------------------------------------------
    def namespaces(self) -> list[str]:
        """Namespaces under which the bag holds graph topics."""
        found = set()
        for name, typ in self.topics.items():
            # the longest relative name that fits: /pcaif/arm/joint_states is arm/joint_states under /pcaif,
            # not ros2_control's joint_states under /pcaif/arm
            fits = [t.name for t in TOPICS if typ == t.type and name.endswith("/" + t.name)]
            if fits:
                rel = max(fits, key=len)
                found.add(name[: -len(rel) - 1] or "/")
        return sorted(found)

    def graph_topic(self, key: str, namespace: str | None = None, required: bool = True) -> str | None:
        """The bag's absolute name of the graph topic ``key`` (see ``pcaif_ros.topics``)."""
        t = topic(key)
        if namespace is None:
            ns = self.namespaces()
            if len(ns) > 1:
                raise BagError(f"{self.path}: graph topics under several namespaces {ns}: choose one with --namespace")
            namespace = ns[0] if ns else "/pcaif"
        name = resolve(t.name, namespace)
        typ = self.topics.get(name)
        if typ is None:
            if required:
                raise BagError(f"{self.path}: the bag has no topic {name} ({t.type}, {t.meaning}); "
                               f"it has: {', '.join(sorted(self.topics)) or 'no topics'}")
            return None
        if typ != t.type:
            raise BagError(f"{self.path}: topic {name} has type {typ}, expected {t.type}")
        return name

    # -- messages ---------------------------------------------------------------------------------
    def messages(self, topics: list[str] | None = None) -> Iterator[BagMessage]:
        """Messages in time order (of the selected topics), storage failures as BagError."""
        conns = [c for c in self.connections if topics is None or c.topic in topics]
        if topics is not None:
            unknown = sorted(set(topics) - {c.topic for c in self.connections})
            if unknown:
                raise BagError(f"{self.path}: no topic(s) {unknown} in the bag; it has {sorted(self.topics)}")
        it = self.reader.messages(connections=conns) if conns else iter(())
        i = 0
        while True:
            try:
                conn, ts, data = next(it)
            except StopIteration:
                return
            except Exception as exc:  # rosbags raises many kinds: each becomes a BagError naming the file  # noqa: BLE001
                raise BagError(self._corrupt(i, exc)) from None
            yield BagMessage(conn.topic, conn.msgtype, int(ts), data, i)
            i += 1

    def _corrupt(self, read: int, exc: BaseException) -> str:
        """The error of a storage file the reader failed on: the file and the offset of the damage
        (:mod:`pcaif_bag.mcap_check`), not the reader's internal exception."""
        for f in self.files:
            if f.suffix == ".mcap":
                try:
                    damage = find_damage(f)
                except (OSError, struct.error):
                    damage = None
                if damage:
                    return f"{f}: corrupt MCAP data after {read} messages: {damage}"
        return f"{self._where()}: corrupt data after {read} messages: {_reason(exc)}"

    def deserialize(self, msg: BagMessage) -> Any:
        try:
            return self.typestore.deserialize_cdr(msg.data, msg.msgtype)
        except Exception as exc:  # rosbags raises many kinds: each becomes a BagError naming the file  # noqa: BLE001
            raise BagError(f"{self._where()}: message {msg.index} on {msg.topic} does not deserialise "
                           f"as {msg.msgtype}: {_reason(exc)}") from None

    def verify(self) -> dict[str, int]:
        """Read every message and deserialise it; check the counts against the metadata."""
        counts: dict[str, int] = {}
        for m in self.messages():
            self.deserialize(m)
            counts[m.topic] = counts.get(m.topic, 0) + 1
        meta = self.counts()
        for t, n in meta.items():
            if counts.get(t, 0) != n:
                raise BagError(f"{self._where()}: metadata.yaml says {n} messages on {t}, the storage holds "
                               f"{counts.get(t, 0)} (truncated or inconsistent bag)")
        return counts

    def close(self) -> None:
        with contextlib.suppress(Exception):  # closing a reader that failed: its error was reported
            self.reader.close()

    def __enter__(self) -> Bag:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def open_bag(path: str | Path) -> Bag:
    return Bag(path)


def _reason(exc: BaseException) -> str:
    text = str(exc) or type(exc).__name__
    return text if type(exc).__name__ in text else f"{text} ({type(exc).__name__})"


def episodes(bag: Bag, namespace: str | None = None) -> list[dict[str, Any]]:
    """The episodes of a bag: from the arm's ``episode/begin`` announcements (JSON), else from the
    ``episode/start`` requests. Each: {episode, letter, steps, stamp0, time} (time: log time, ns)."""
    begin = bag.graph_topic("begin", namespace, required=False)
    start = bag.graph_topic("start", namespace, required=False)
    out: list[dict[str, Any]] = []
    if begin is not None:
        for m in bag.messages([begin]):
            text = bag.deserialize(m).data
            try:
                info = json.loads(text)
            except json.JSONDecodeError:
                raise BagError(f"{bag.path}: message {m.index} on {begin} is not JSON: {text[:80]!r}") from None
            if not isinstance(info, dict):
                raise BagError(f"{bag.path}: message {m.index} on {begin} is not a JSON object: {text[:80]!r}")
            if "stamp0_ns" in info:  # the arm's announcement: {episode, letter, steps, stamp0_ns, dt_ns}
                info["stamp0"] = int(info["stamp0_ns"])
            info["time"] = m.timestamp
            out.append(info)
        if out:
            return out
    if start is not None:
        for k, m in enumerate(bag.messages([start])):
            try:
                req = StartRequest.parse(bag.deserialize(m).data)
            except ValueError:
                continue
            out.append({"episode": k if req.episode is None else req.episode, "letter": req.letter,
                        "time": m.timestamp})
    return out
