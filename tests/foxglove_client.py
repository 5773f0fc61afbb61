"""A Foxglove WebSocket client for the live view's tests (the ``websockets`` library, in a thread of
its own): it collects the advertised channels, subscribes to every one, and keeps every message
data frame per topic in arrival order, with its log time."""

from __future__ import annotations

import asyncio
import json
import socket
import struct
import threading

import websockets
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def protobuf_class(schema_name: str, descriptor_set: bytes) -> type:
    """The message class of a protobuf schema from its FileDescriptorSet alone (what a Foxglove
    channel advertises, base64-decoded), as the Foxglove app reads it."""
    pool = descriptor_pool.DescriptorPool()
    pending = list(descriptor_pb2.FileDescriptorSet.FromString(descriptor_set).file)
    added: set[str] = set()
    while pending:  # dependencies first, whatever order the set lists them in
        ready = [f for f in pending if set(f.dependency) <= added]
        assert ready, f"unresolvable imports in {[f.name for f in pending]}"
        for f in ready:
            pool.Add(f)
            added.add(f.name)
            pending.remove(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema_name))  # type: ignore[no-any-return]


class FoxgloveClient:
    """A Foxglove WebSocket client in a thread of its own: collects the advertised channels,
    subscribes to all of them, and keeps every message data frame (per topic, in arrival order)."""

    def __init__(self, url: str, expect_topics: set[str]) -> None:
        self.url, self.expect = url, expect_topics
        self.subprotocol = None
        self.server_info: dict = {}
        self.channels: dict[int, dict] = {}
        self.messages: dict[str, list[bytes]] = {}
        self.log_times: dict[str, list[int]] = {}
        self.subscribed = threading.Event()
        self.error: BaseException | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=lambda: asyncio.run(self._main()), daemon=True)
        self._thread.start()

    async def _main(self) -> None:
        try:
            async with websockets.connect(self.url, subprotocols=SUBPROTOCOLS, max_size=None) as ws:
                self.subprotocol = ws.subprotocol
                by_sub: dict[int, tuple[int, str]] = {}  # subscription id -> (channel id, topic)
                watch = asyncio.create_task(self._close_when_stopped(ws))
                # one recv per frame, no timeout task each (a task per frame made a loaded test
                # process read slower than the bridge sends); close() ends the loop
                async for frame in ws:
                    if isinstance(frame, str):
                        msg = json.loads(frame)
                        if msg["op"] == "serverInfo":
                            self.server_info = msg
                        elif msg["op"] == "advertise":
                            self.channels.update({c["id"]: c for c in msg["channels"]})
                            if self.expect <= {c["topic"] for c in self.channels.values()}:
                                # every channel advertised so far, then each one advertised later
                                new = sorted(set(self.channels) - {c for c, _ in by_sub.values()})
                                subs = [{"id": len(by_sub) + i, "channelId": cid} for i, cid in enumerate(new)]
                                by_sub.update({s["id"]: (s["channelId"], self.channels[s["channelId"]]["topic"])
                                               for s in subs})
                                await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                                self.subscribed.set()
                        continue
                    op, sub_id, log_time = struct.unpack_from("<BIQ", frame)
                    if op == 1:  # message data: opcode, subscription id, log time, payload
                        self.messages.setdefault(by_sub[sub_id][1], []).append(bytes(frame[13:]))
                        self.log_times.setdefault(by_sub[sub_id][1], []).append(log_time)
                watch.cancel()
        except websockets.ConnectionClosed as exc:  # the server's close, or ours from close()
            if not self._stop.is_set():
                self.error = exc
        except BaseException as exc:  # reported by the test  # noqa: BLE001
            self.error = exc

    async def _close_when_stopped(self, ws: websockets.ClientConnection) -> None:
        while not self._stop.is_set():
            await asyncio.sleep(0.05)
        await ws.close()

    def count(self, topic: str) -> int:
        return len(self.messages.get(topic, ()))

    def close(self) -> None:
        self._stop.set()
        self._thread.join(10)
