"""The recorder's writing side: :class:`BagSink` owns the rosbags ``Writer`` of one bag directory
(MCAP or sqlite3) and writes, in a thread of its own, what the subscriptions queue."""

from __future__ import annotations

import contextlib
import errno
import os
import queue
import threading
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from rosbags.interfaces import Connection, Qos
from rosbags.rosbag2 import StoragePlugin, Writer, WriterError

from pcaif_bag.errors import RecorderError
from pcaif_bag.typesupport import ensure_type, typestore

__all__ = ["BagSink", "STORAGES"]

STORAGES = ("mcap", "sqlite3")
_STOP: tuple[Any, ...] = ("stop",)  # the writer thread's last item (compared by identity)


class BagSink:
    """Owns the rosbags ``Writer``; a thread writes what the queue brings, in order.

    ``add_topic`` and ``put`` may be called from any thread. Write failures (full disk, I/O
    errors) stop the writing and are kept in ``error``; ``close()`` finalises the bag."""

    def __init__(self, output: str | os.PathLike[str], storage: str = "mcap", custom: Mapping[str, object] | None = None) -> None:
        if storage not in STORAGES:
            raise RecorderError(f"storage must be one of {', '.join(STORAGES)}, got {storage!r}")
        self.path = Path(output).absolute()
        if self.path.exists() or self.path.is_symlink():
            raise RecorderError(f"{self.path} exists already: refusing to overwrite a bag (choose a new output)")
        parent = self.path.parent
        try:
            parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise RecorderError(f"cannot create the directory {parent} for the bag: {exc.strerror or exc}") from None
        if not os.access(parent, os.W_OK | os.X_OK):
            raise RecorderError(f"cannot write the bag {self.path}: the directory {parent} is not writable")
        self.plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
        self.storage = storage
        self.custom = dict(custom or {})
        self.queue: queue.SimpleQueue[tuple[Any, ...]] = queue.SimpleQueue()
        self.connections: dict[int, Connection] = {}
        self.counts: dict[str, int] = {}
        self.received = 0
        self.written = 0
        self.dropped = 0
        self.first_ns: int | None = None  # wall-clock time of the first and (about) the last message
        self.last_ns = 0
        self.error: RecorderError | None = None
        self.closed = False
        self._keys = 0
        self._lock = threading.Lock()
        self._opened = threading.Event()
        # the storage (sqlite3 in particular) is opened, written and closed in the writer thread
        self._thread = threading.Thread(target=self._run, name="bag-writer", daemon=True)
        self._thread.start()
        self._opened.wait()
        if self.error is not None:
            self._thread.join()
            self.closed = True
            raise self.error

    # -- producers ---------------------------------------------------------------------------
    def add_topic(self, topic: str, msgtype: str, offered_qos: Sequence[Qos]) -> int:
        """Register a connection; returns the key to ``put`` its messages with."""
        ensure_type(msgtype, where=f"topic {topic}: ")
        store = typestore()
        msgdef, _ = store.generate_msgdef(msgtype, ros_version=2)
        rihs01 = store.hash_rihs01(msgtype)
        with self._lock:
            self._keys += 1
            key = self._keys
        self.queue.put(("topic", key, topic, msgtype, msgdef, rihs01, list(offered_qos)))
        return key

    def put(self, key: int, timestamp: int, data: bytes | memoryview) -> None:
        self.received += 1
        self.last_ns = time.time_ns()
        if self.first_ns is None:
            self.first_ns = self.last_ns
        self.queue.put((key, timestamp, data))

    # -- the writer thread -------------------------------------------------------------------
    def _run(self) -> None:
        try:
            writer = Writer(self.path, version=9, storage_plugin=self.plugin)
            writer.open()
        except (OSError, WriterError) as exc:
            self.error = RecorderError(
                f"cannot open the bag {self.path} for writing: {getattr(exc, 'strerror', None) or exc}")
            self._opened.set()
            return
        self._opened.set()
        get = self.queue.get
        conns = self.connections
        while True:
            item = get()
            if item is _STOP:
                break
            if item[0] == "topic":
                _, key, topic, msgtype, msgdef, rihs01, qos = item
                if self.error is None:
                    try:
                        conns[key] = writer.add_connection(
                            topic, msgtype, msgdef=msgdef, rihs01=rihs01, offered_qos_profiles=qos)
                        self.counts.setdefault(topic, 0)
                    except Exception as exc:  # the writer's errors (rosbags, sqlite, OS) are reported, never lost  # noqa: BLE001
                        self.error = RecorderError(f"writing the bag {self.path} failed: {type(exc).__name__}: {exc}")
                continue
            if self.error is not None:
                self.dropped += 1
                continue
            try:
                key, ts, data = item
                conn = conns[key]
                writer.write(conn, ts, data)
                self.written += 1
                self.counts[conn.topic] += 1
            except OSError as exc:
                self.dropped += 1
                self.error = RecorderError(self._describe_oserror(exc))
            except Exception as exc:  # rosbags WriterError, sqlite errors: keep the reason  # noqa: BLE001
                self.dropped += 1
                self.error = RecorderError(f"writing the bag {self.path} failed: {type(exc).__name__}: {exc}")
        self._finalise(writer)

    def _finalise(self, writer: Writer) -> None:
        for k, v in self.custom.items():
            writer.set_custom_data(str(k), str(v))
        writer.set_custom_data("pcaif_bag.received", str(self.received))
        writer.set_custom_data("pcaif_bag.written", str(self.written))
        writer.set_custom_data("pcaif_bag.dropped", str(self.dropped))
        try:
            writer.close()
        except Exception as exc:  # the writer's errors (rosbags, sqlite, OS) are reported, never lost  # noqa: BLE001
            reason = self._describe_oserror(exc) if isinstance(exc, OSError) else \
                f"finalising the bag {self.path} failed: {type(exc).__name__}: {exc}"
            self.error = self.error or RecorderError(reason + "; the bag is not finalised")
            with contextlib.suppress(Exception):  # the first error is the one reported
                writer.abort()

    def _describe_oserror(self, exc: OSError) -> str:
        code = exc.errno
        what = exc.strerror or str(exc)
        if code is not None:
            what = {errno.ENOSPC: "the disk is full", errno.EDQUOT: "the disk quota is exceeded",
                    errno.EFBIG: "the file size limit is reached"}.get(code, what)
        return f"writing the bag {self.path} failed: {what} ({errno.errorcode.get(code, code) if code is not None else None})"

    def pending(self) -> int:
        return self.queue.qsize()

    def close(self) -> None:
        """Write what is queued, then finalise the bag (metadata.yaml, storage summary)."""
        if self.closed:
            return
        self.closed = True
        self.queue.put(_STOP)
        self._thread.join()
