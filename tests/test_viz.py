"""The live view (pcaif_viz): a real WebSocket client (the ``websockets`` library) against the
bridge beside a running graph. It sees every graph topic advertised with its ``ros2msg`` schema,
subscribes, and every message it receives deserialises, with a rosbags typestore built from the
advertised schema alone, to exactly what a plain rclpy subscriber of the graph saw. Clients that
send garbage, vanish mid-stream or never read do not disturb the graph (its episodes give the same
numbers). A port in use: a clear error and a non-zero exit, alone and through ``pcaif graph run``."""

from __future__ import annotations

import json
import os
import signal
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from pcaif_graph.liveview import start_bridge
from pcaif_interfaces.action import WriteLetter
from pcaif_ros import topics
from pcaif_ros.qos import FEEDBACK_QOS

from foxglove_client import SUBPROTOCOLS, FoxgloveClient, free_port
from graph_util import STEP_KEYS, domain_id, make_models, running_graph

pytestmark = pytest.mark.graph
ROOT = Path(__file__).resolve().parents[1]
STEPS = 40


def _listening_addresses(port: int) -> set[str]:
    """Local IPv4 addresses with a TCP socket listening on ``port`` (from /proc/net/tcp)."""
    out = set()
    for line in Path("/proc/net/tcp").read_text().splitlines()[1:]:
        local, state = line.split()[1], line.split()[3]
        addr, p = local.split(":")
        if state == "0A" and int(p, 16) == port:
            out.add(socket.inet_ntoa(struct.pack("<I", int(addr, 16))))
    return out


def _mask_frame(payload: bytes, opcode: int = 0x1) -> bytes:
    """One masked client frame (RFC 6455) of ``payload``."""
    mask = os.urandom(4)
    n = len(payload)
    head = bytes([0x80 | opcode]) + (bytes([0x80 | n]) if n < 126 else bytes([0x80 | 126]) + struct.pack(">H", n))
    return head + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(payload))


def _raw_handshake(port: int, rcvbuf: int | None = None) -> socket.socket:
    """A TCP connection that did the WebSocket upgrade by hand (and then reads only if asked)."""
    s = socket.socket()
    if rcvbuf:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
    s.connect(("127.0.0.1", port))
    s.sendall((f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
               "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n"
               "Sec-WebSocket-Protocol: foxglove.sdk.v1\r\n\r\n").encode())
    head = b""
    while b"\r\n\r\n" not in head:
        head += s.recv(1)
    assert head.startswith(b"HTTP/1.1 101"), head
    return s


def _subscribe_all(channel_ids) -> bytes:
    subs = [{"id": 100 + i, "channelId": c} for i, c in enumerate(sorted(channel_ids))]
    return _mask_frame(json.dumps({"op": "subscribe", "subscriptions": subs}).encode())


def _values(msg, type_: str) -> np.ndarray:
    if type_.endswith("PointStamped"):
        return np.array([msg.point.x, msg.point.y])
    return np.asarray(msg.position, dtype=np.float64)


PROBE_GOAL = bytes([0xFF] * 16)  # the goal id of the probes of the feedback channel: no goal's


def _goal_id(cdr: bytes) -> bytes:
    """The goal id of a serialized action feedback message (its first field, after the CDR header)."""
    return cdr[4:20]


def _wait(cond, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not cond():
        assert time.monotonic() < deadline, what
        time.sleep(0.05)


def test_foxglove_client_sees_every_graph_topic_as_the_graph_published_it(tmp_path):
    vp, mp = make_models(tmp_path)
    params = {"visual_pcrnn": {"model": str(vp)}, "motor_pcrnn": {"model": str(mp)},
              "aif_controller": {"timeout": 0.5}, "arm_sim": {"steps": STEPS, "timeout": 2.0}}
    port = free_port()
    names = {t.name: topics.resolve(t.name) for t in topics.TOPICS}
    with running_graph(params, tmp_path, listen=STEP_KEYS) as (procs, client):
        url = start_bridge(procs, client, topics.DEFAULT_NAMESPACE, port, prefer_install=False)
        assert url == f"ws://127.0.0.1:{port}"
        assert _listening_addresses(port) == {"127.0.0.1"}  # this machine only, unless asked
        fox = FoxgloveClient(url, set(names.values()))
        _wait(fox.subscribed.is_set, 15, f"not every topic advertised: {fox.error!r} {fox.channels}")
        # a topic outside the table, published under the namespace: discovered and served too. Its
        # first message reaching the client also says that the server has taken in the client's
        # subscription to the table's topics (one connection's requests are handled in order)
        from std_msgs.msg import String

        from pcaif_ros.qos import EVENT_QOS

        extra = client.node.create_publisher(String, "extra/note", EVENT_QOS)
        deadline = time.monotonic() + 20
        while not fox.count("/pcaif/extra/note"):
            assert time.monotonic() < deadline, "a topic published under the namespace was not served"
            extra.publish(String(data="hello Foxglove"))
            client.spin_for(0.2)
        first = [client.run_episode(letter, i, procs) for i, letter in enumerate("ab")]
        assert all(r.ok for r in first), [r.reason for r in first]
        per_step = [t for t in topics.step_topics()]
        _wait(lambda: all(fox.count(names[t.name]) >= 2 * STEPS for t in per_step), 15,
              f"the client did not get every step's messages: { {t.name: fox.count(names[t.name]) for t in per_step} }")

        # clients that misbehave, while the good one stays: garbage, a vanished one, one that never reads
        ids = list(fox.channels)
        garbage = _raw_handshake(port)
        for frame in (_mask_frame(b"\x00\xffnot a message", 0x2), _mask_frame(b"{not json"),
                      _mask_frame(b'{"op": "subscribe", "subscriptions": [{"id": 1, "channelId": 987654}]}'),
                      _mask_frame(b'{"op": "unsubscribe", "subscriptionIds": [42]}'), _mask_frame(b'{"op": 5}'),
                      b"\x81\x05hello"):  # unmasked: a protocol error
            try:
                garbage.sendall(frame)
            except OSError:
                break  # the server closed on it
        vanished = _raw_handshake(port)
        vanished.sendall(_subscribe_all(ids))
        vanished.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
        vanished.close()  # RST: gone without a close frame
        stalled = _raw_handshake(port, rcvbuf=4096)
        stalled.sendall(_subscribe_all(ids))  # and never reads again
        time.sleep(0.5)
        before = {t: fox.count(names[t.name]) for t in per_step}
        again = [client.run_episode(letter, i, procs) for i, letter in enumerate("ab", start=2)]
        assert all(r.ok for r in again), [r.reason for r in again]
        _wait(lambda: all(fox.count(names[t.name]) >= before[t] + 2 * STEPS for t in per_step), 15,
              "the good client stopped getting messages")
        time.sleep(0.3)
        procs.check_alive()  # the bridge and the nodes are still up
        fox.close()
        garbage.close()
        stalled.close()
    assert fox.error is None, repr(fox.error)
    assert fox.subprotocol in SUBPROTOCOLS
    # the same episodes as before the misbehaving clients came, value for value
    for a, b in zip(first, again):
        for key in STEP_KEYS:
            np.testing.assert_array_equal(a.signals[key], b.signals[key], err_msg=key)

    # every graph topic advertised as foxglove_bridge does: CDR messages, ros2msg schemas
    by_topic = {c["topic"]: c for c in fox.channels.values()}
    store = get_typestore(Stores.EMPTY)
    for t in topics.TOPICS:
        c = by_topic[names[t.name]]
        assert (c["encoding"], c["schemaEncoding"], c["schemaName"]) == ("cdr", "ros2msg", t.type), c
        if t.type not in store.types:
            store.register(get_types_from_msg(c["schema"], t.type))  # the advertised schema, nothing else
    assert "MSG: std_msgs/Header" in by_topic[names["arm/pen"]]["schema"]
    c = by_topic["/pcaif/extra/note"]
    assert (c["encoding"], c["schemaEncoding"], c["schemaName"]) == ("cdr", "ros2msg", "std_msgs/msg/String"), c
    assert store.deserialize_cdr(fox.messages["/pcaif/extra/note"][0], "std_msgs/msg/String").data == "hello Foxglove"

    def decoded(key):
        t = topics.topic(key)
        return [store.deserialize_cdr(p, t.type) for p in fox.messages[names[t.name]]]

    # each per-step signal the client received equals what the rclpy subscriber of the runner saw
    results = first + again
    for key in STEP_KEYS:
        got = np.array([_values(m, topics.topic(key).type) for m in decoded(key)])
        want = np.concatenate([r.signals[key] for r in results])
        assert got.shape == want.shape, key
        np.testing.assert_array_equal(got, want, err_msg=key)
    begins = [json.loads(m.data) for m in decoded("begin")]
    assert [(b["episode"], b["letter"]) for b in begins] == [(0, "a"), (1, "b"), (2, "a"), (3, "b")]
    assert [b["run_id"] for b in begins] == [procs.run_id] * 4
    # the pen trace (visualization_msgs/Marker) of each episode's last step is what the arm wrote
    traces = decoded("pen_marker")
    assert len(traces) == 4 * STEPS
    for i, r in enumerate(results):
        last = traces[(i + 1) * STEPS - 1]
        pts = np.array([[p.x, p.y] for p in last.points])
        np.testing.assert_array_equal(pts, r.signals["pen"], err_msg=f"pen trace of episode {i}")
        assert last.header.frame_id == topics.FRAME_ID


def _env() -> dict:
    return dict(os.environ, ROS_DOMAIN_ID=str(domain_id()), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")


@pytest.fixture(scope="module")
def built():
    p = subprocess.run([str(ROOT / "scripts" / "build_ws.sh")], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr


def test_a_port_in_use_is_a_clear_error_and_a_non_zero_exit(built, tmp_path):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        t0 = time.monotonic()
        alone = subprocess.run([sys.executable, "-m", "pcaif_viz.bridge", "--ros-args", "-p", f"port:={port}"],
                               env=_env(), capture_output=True, text=True, timeout=60)
        assert alone.returncode == 2, alone.stderr
        assert f"cannot serve on 127.0.0.1:{port}" in alone.stderr and "in use" in alone.stderr, alone.stderr
        assert time.monotonic() - t0 < 30
        viz = subprocess.run([sys.executable, "-m", "pcaif_apps.cli", "viz", "--port", str(port)],
                             env=_env(), capture_output=True, text=True, timeout=60)
        assert viz.returncode == 2 and "in use" in viz.stderr, viz.stderr
        vp, mp = make_models(tmp_path)
        graph = subprocess.run([sys.executable, "-m", "pcaif_apps.cli", "graph", "run", "--letters", "a",
                                "--visual", str(vp), "--motor", str(mp), "--steps", "10", "--python",
                                "--foxglove", str(port), "--metrics", str(tmp_path / "m.json")],
                               env=_env(), capture_output=True, text=True, timeout=120, cwd=ROOT)
    # refused before anything starts (exit 2, nothing written); a port taken after this check is the
    # bridge's refusal (exit 3, "node pcaif_viz refused to start")
    assert graph.returncode == 2, graph.stderr
    assert f"--foxglove {port}: cannot serve on 127.0.0.1:{port}: Address already in use" in graph.stderr, graph.stderr
    assert not (tmp_path / "m.json").exists()
    bad = subprocess.run([sys.executable, "-m", "pcaif_apps.cli", "graph", "run", "--letters", "a",
                          "--foxglove", "70000"], env=_env(), capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "a port is in [1, 65535]" in bad.stderr, bad.stderr
    # and with the port free: the bridge from the install space (ros2 run's entry point), stopped cleanly with the
    # graph; a `pcaif viz` already watching the namespace is an observer, not another graph (no exit 5), and sees it
    env, free, other = _env(), free_port(), free_port()
    watcher = subprocess.Popen([sys.executable, "-m", "pcaif_apps.cli", "viz", "--port", str(other)], env=env,
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        _wait(lambda: watcher.poll() is not None or "127.0.0.1" in _listening_addresses(other), 30, "pcaif viz did not serve")
        ok = subprocess.run([sys.executable, "-m", "pcaif_apps.cli", "graph", "run", "--letters", "a", "--visual", str(vp),
                             "--motor", str(mp), "--steps", "10", "--foxglove", str(free),
                             "--metrics", str(tmp_path / "ok.json")], env=env, capture_output=True, text=True, timeout=120,
                            cwd=ROOT)
    finally:
        watcher.send_signal(signal.SIGINT)
        watched = watcher.communicate(timeout=30)[0]
    assert ok.returncode == 0, ok.stderr
    assert watcher.returncode == 0 and "messages forwarded" in watched and "stopping: 0 messages" not in watched, watched
    assert f"live view on ws://127.0.0.1:{free}" in ok.stderr, ok.stderr
    m = json.loads((tmp_path / "ok.json").read_text())
    assert m["episodes_ok"] == 1 and m["nodes_started_from"]["pcaif_viz"] == "install"
    assert m["node_exit_codes"]["pcaif_viz"] == 0, m["node_exit_codes"]


def _field_type(store, typename: str, fields: str) -> str:
    """The base type a Foxglove message path's fields ('point.y', 'position[0]', 'name[:]') lead
    to in ``typename``; KeyError naming the missing field."""
    from rosbags.interfaces import Nodetype

    node: tuple = (Nodetype.NAME, typename)
    for part in fields.split("."):
        name, _, index = part.partition("[")
        if node[0] != Nodetype.NAME:
            raise KeyError(f"{part}: not a message")
        found = dict(store.fielddefs[node[1]][1])
        if name not in found:
            raise KeyError(f"{node[1]} has no field {name!r}")
        node = found[name]
        if index:
            if node[0] not in (Nodetype.ARRAY, Nodetype.SEQUENCE):
                raise KeyError(f"{name} is not an array")
            node = node[1][0]
    return node[1][0] if node[0] == Nodetype.BASE else node[1]


def test_the_shipped_layout_is_the_generated_one_and_plots_real_fields():
    from pcaif_viz.layout import build_layout

    shipped = json.loads((ROOT / "docs" / "foxglove" / "pcaif.json").read_text())
    assert shipped == build_layout(topics.DEFAULT_NAMESPACE), "regenerate: python -m pcaif_viz.layout docs/foxglove/pcaif.json"
    # the panels are arranged in the tree, each once
    def leaves(tree):
        return [tree] if isinstance(tree, str) else leaves(tree["first"]) + leaves(tree["second"])
    assert sorted(leaves(shipped["layout"])) == sorted(shipped["configById"])
    assert {k.split("!")[0] for k in shipped["configById"]} == {"Plot", "3D", "StateTransitions"}
    three_d = shipped["configById"]["3D!canvas"]
    assert three_d["topics"]["/pcaif/arm/scene"]["visible"] and three_d["followTf"] == topics.FRAME_ID  # the arm
    # every message path names a graph topic and a field of its type that is a number or a string
    store = get_typestore(Stores.ROS2_JAZZY)
    by_name = {topics.resolve(t.name): t for t in topics.TOPICS}
    paths = []
    for cfg in shipped["configById"].values():
        for s in cfg.get("paths", []):
            paths += [s["value"]] + ([s["xValuePath"]] if "xValuePath" in s else [])
        for name in cfg.get("topics", {}):  # the 3D panel: the arm's scene and the graph's markers
            assert name == "/pcaif/arm/scene" or by_name[name].type == "visualization_msgs/msg/Marker", name
    assert len(paths) >= 15
    numeric = {"float64", "string"}
    seen = set()
    for p in paths:
        topic, _, fields = p.partition(".")
        assert topic in by_name, f"{p}: not a graph topic"
        assert _field_type(store, by_name[topic].type, fields) in numeric, p
        seen.add(by_name[topic].key)
    assert {"pen", "o_v", "eps_v", "eps_m", "error", "error_sq", "c_v", "c_m"} <= seen


def test_a_client_that_never_reads_loses_messages_not_the_graph(tmp_path):
    """The SDK queues a bounded number of messages per client and drops the oldest for a client
    that does not read: that client gets a fraction, the graph and the other clients everything."""
    vp, mp = make_models(tmp_path)
    steps = 800
    params = {"visual_pcrnn": {"model": str(vp)}, "motor_pcrnn": {"model": str(mp)},
              "aif_controller": {"timeout": 0.5},
              # paced at 100 steps/s (8 s; ~2,500 messages/s to each client): the reading client keeps up on
              # a loaded machine (at 200 it got 389 and 482 of 800 at load 4-9), the stalled one never reads
              "arm_sim": {"steps": steps, "timeout": 2.0, "rate": 100.0}}
    port = free_port()
    names = {topics.resolve(t.name) for t in topics.TOPICS}
    with running_graph(params, tmp_path, listen=("pen",)) as (procs, client):
        url = start_bridge(procs, client, topics.DEFAULT_NAMESPACE, port, prefer_install=False)
        fox = FoxgloveClient(url, names)
        _wait(fox.subscribed.is_set, 15, f"not every topic advertised: {fox.error!r}")
        stalled = _raw_handshake(port, rcvbuf=4096)
        stalled.sendall(_subscribe_all(list(fox.channels)))
        time.sleep(0.5)
        r = client.run_episode("a", 0, procs, timeout=60)
        assert r.ok, r.reason
        per_step = [topics.resolve(t.name) for t in topics.step_topics()]
        # (the bridge also draws the arm for every joint state, its whole pen trace each time, which takes a
        # loaded machine's bridge a while at 800 steps: the wait is for everything, not for a speed)
        _wait(lambda: all(fox.count(n) >= steps for n in per_step), 90,
              f"the reading client did not get everything: {min(fox.count(n) for n in per_step)} of {steps}")
        procs.check_alive()
        got = sum(fox.count(n) for n in per_step)
        fox.close()
        # what the stalled client has waiting for it, once it reads at last
        stalled.settimeout(1.0)
        buf = bytearray()
        try:
            while chunk := stalled.recv(1 << 20):
                buf += chunk
        except TimeoutError:
            pass
        stalled.close()
    i = data_frames = 0
    while i + 2 <= len(buf):
        n, j = buf[i + 1] & 0x7F, i + 2
        if n == 126:
            n, j = struct.unpack_from(">H", buf, j)[0], j + 2
        elif n == 127:
            n, j = struct.unpack_from(">Q", buf, j)[0], j + 8
        if j + n > len(buf):
            break
        data_frames += (buf[i] & 0x0F) == 0x2
        i = j + n
    assert got == len(per_step) * steps
    print(f"stalled client: {data_frames} of {got} messages")
    assert 0 < data_frames < 0.8 * got, (data_frames, got)
    assert len(r.signals["pen"]) == steps


def test_the_live_view_serves_the_write_actions_feedback_with_its_schema(tmp_path):
    """The bridge advertises ``write/_action/feedback`` with the ros2msg schema made from the
    .action file; a client decodes each step's feedback with that schema alone, and it is what the
    action client of the goal received."""
    from pcaif_graph.writer import LetterWriter, start_episode_server

    vp, mp = make_models(tmp_path)
    params = {"visual_pcrnn": {"model": str(vp)}, "motor_pcrnn": {"model": str(mp)}, "aif_controller": {},
              "arm_sim": {"steps": STEPS}}
    name, type_ = topics.resolve(topics.WRITE.feedback_topic), topics.WRITE.feedback_type
    with running_graph(params, tmp_path, listen=()) as (procs, client):
        start_episode_server(procs, client, "abc", prefer_install=False)
        url = start_bridge(procs, client, topics.DEFAULT_NAMESPACE, free_port(), prefer_install=False)
        fox = FoxgloveClient(url, {name})
        _wait(fox.subscribed.is_set, 15, f"the feedback topic was not advertised: {fox.error!r} {fox.channels}")
        # the server has taken in the subscription once a probe (a goal id of no goal) reaches the client
        probe = WriteLetter.Impl.FeedbackMessage()
        probe.goal_id.uuid = list(PROBE_GOAL)
        prober = client.node.create_publisher(WriteLetter.Impl.FeedbackMessage, name, FEEDBACK_QOS)
        deadline = time.monotonic() + 20
        while not fox.count(name):
            assert time.monotonic() < deadline, "a feedback message published beside the server was not served"
            prober.publish(probe)
            client.spin_for(0.2)
        client.node.destroy_publisher(prober)

        def probes() -> int:
            return sum(_goal_id(p) == PROBE_GOAL for p in fox.messages[name])
        client.writer = LetterWriter(client)
        client.writer.wait_ready(procs, 30.0)
        client.steps = STEPS
        # the probe proves the bridge's reader, not that it has matched the episode server's writer: a
        # goal's feedback reaching the client does (a warm-up goal, again until one has, on a loaded machine)
        for episode in range(3):
            assert client.run_episode("a", episode, procs).ok
            deadline = time.monotonic() + 3.0
            while fox.count(name) == probes() and time.monotonic() < deadline:
                time.sleep(0.05)
            if fox.count(name) > probes():
                break
        else:
            raise AssertionError("no feedback of the episode server reached the live view's client in 3 goals")
        r = client.run_episode("c", episode + 1, procs)
        assert r.ok, r.reason
        # the result comes after every feedback the server sent: each step's, exactly once, in order
        assert r.result.feedback_sent == STEPS and client.writer.missing == 0
        assert [f.step for f in client.writer.feedback] == list(range(STEPS))
        goal = bytes(client.writer.goal_id.uuid)

        def of_goal() -> list[bytes]:
            return [p for p in list(fox.messages[name]) if _goal_id(p) == goal]
        _wait(lambda: len(of_goal()) >= STEPS, 15, f"{len(of_goal())} of {STEPS} feedback messages")
        fox.close()
    channel = next(c for c in fox.channels.values() if c["topic"] == name)
    assert (channel["encoding"], channel["schemaEncoding"], channel["schemaName"]) == ("cdr", "ros2msg", type_)
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(channel["schema"], type_))  # the advertised schema, nothing else
    got = [store.deserialize_cdr(p, type_).feedback for p in of_goal()]
    assert [f.step for f in got] == list(range(STEPS))
    assert [(f.step, f.sensory_error, f.recognized, f.recognized_prob) for f in got] == [
        (f.step, f.sensory_error, f.recognized, f.recognized_prob) for f in client.writer.feedback]
