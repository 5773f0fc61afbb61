"""Start the graph's nodes as separate processes, run episodes through it, stop it cleanly.

:class:`GraphProcesses` starts each node from the colcon install space (``ros_ws/install``) when
it is built, else with ``python -m <package>.<package>``; :class:`GraphClient` is the runner's own
node: it sends ``episode/start``, follows ``episode/begin`` / ``episode/status`` and the signals
the metrics need. Used by ``pcaif graph run``, ``scripts/bench_graph.py`` and the tests.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional, Sequence

import numpy as np
import yaml

from pcaif_ros import topics

__all__ = ["NODES", "project_root", "install_dir", "node_command", "GraphProcesses", "GraphClient",
           "EpisodeResult", "GraphError", "NodeDied", "write_params", "start_recorder"]

# node name -> (package, executable)
NODES = {
    "visual_pcrnn": ("visual_pcrnn_node", "visual_pcrnn_node"),
    "motor_pcrnn": ("motor_pcrnn_node", "motor_pcrnn_node"),
    "aif_controller": ("aif_controller_node", "aif_controller_node"),
    "arm_sim": ("arm_sim_node", "arm_sim_node"),
}
RECORDER = ("pcaif_bag", "recorder", "pcaif_bag.recorder")


class GraphError(RuntimeError):
    """The graph could not start or run (the message says which node and why)."""


class NodeDied(GraphError):
    pass


def project_root() -> Path:
    env = os.environ.get("PCAIF_ROOT")
    if env:
        return Path(env)
    here = Path(__file__).resolve()
    for d in (Path.cwd(), *Path.cwd().parents, *here.parents):
        if (d / "ros_ws").is_dir() and (d / "src" / "pcaif_core").is_dir():
            return d
    return Path.cwd()


def install_dir() -> Path:
    return Path(os.environ.get("PCAIF_INSTALL", project_root() / "ros_ws" / "install"))


def _site_packages(prefix: Path) -> list[str]:
    return [str(p) for p in sorted(prefix.glob("lib/python3*/site-packages"))]


def install_env(env: Optional[dict] = None) -> dict:
    """The environment of a sourced install space: AMENT_PREFIX_PATH and PYTHONPATH of every package."""
    env = dict(os.environ if env is None else env)
    inst = install_dir()
    if not inst.is_dir():
        return env
    prefixes = [p for p in sorted(inst.iterdir()) if (p / "share" / p.name / "package.xml").is_file()]
    py = [sp for p in prefixes for sp in _site_packages(p)]
    env["AMENT_PREFIX_PATH"] = os.pathsep.join([str(p) for p in prefixes] + [v for v in [env.get("AMENT_PREFIX_PATH")] if v])
    env["PYTHONPATH"] = os.pathsep.join(py + [v for v in [env.get("PYTHONPATH")] if v])
    return env


def node_command(package: str, executable: str, module: Optional[str] = None, prefer_install: bool = True) -> tuple[list[str], str]:
    """(argv, where) to start an executable: the install space's lib/<package>/<executable>, else
    ``python -m``."""
    exe = install_dir() / package / "lib" / package / executable
    if prefer_install and exe.is_file() and os.access(exe, os.X_OK):
        return [str(exe)], "install"
    return [sys.executable, "-m", module or f"{package}.{executable}"], "python -m"


def stale_install() -> list[str]:
    """Packages whose sources under src/ changed after the last build of ros_ws (the install space
    holds copies of the code: a stale one would run old code)."""
    stamp = install_dir() / ".pcaif-src.sha256"
    src = project_root() / "src"
    if not stamp.is_file() or not src.is_dir():
        return []
    built = stamp.stat().st_mtime
    out = []
    for pkg in sorted(p.name for p in src.iterdir() if (p / "package.xml").is_file()):
        if (install_dir() / pkg).is_dir() and any(f.stat().st_mtime > built for f in (src / pkg).rglob("*.py")
                                                  if "__pycache__" not in f.parts):
            out.append(pkg)
    return out


def write_params(path: Path, per_node: dict[str, dict], namespace: str) -> Path:
    """A ROS params file with one section per node (fully qualified names)."""
    ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    doc = {f"{ns}/{name}": {"ros__parameters": params} for name, params in per_node.items() if params}
    path.write_text(yaml.dump(doc, Dumper=_NoAliasDumper, sort_keys=True))
    return path


class _NoAliasDumper(yaml.SafeDumper):
    """rcl's params parser refuses YAML aliases, which PyYAML writes for values shared by nodes."""

    def ignore_aliases(self, data) -> bool:
        return True


def merge_user_params(path: Optional[str], names: Sequence[str]) -> dict[str, dict]:
    """Sections of a user params file applying to each node: '/**', then 'name', '/**/name',
    '/<ns>/name' (later ones win)."""
    out: dict[str, dict] = {n: {} for n in names}
    if not path:
        return out
    try:
        doc = yaml.safe_load(Path(path).read_text()) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise ValueError(f"cannot read params file {path}: {exc}") from None
    if not isinstance(doc, dict):
        raise ValueError(f"params file {path}: expected a mapping of node names to ros__parameters")
    for key, section in doc.items():
        if not isinstance(section, dict) or "ros__parameters" not in section:
            raise ValueError(f"params file {path}: section {key!r} has no ros__parameters")
        last = str(key).rstrip("/").split("/")[-1]
        for n in names:
            if key in ("/**", "**") or last == n:
                out[n].update(section["ros__parameters"] or {})
    return out


class GraphProcesses:
    """The four nodes as child processes (own session each, so Ctrl-C reaches the runner first and
    it shuts the graph down in order). Output goes to ``log_dir/<node>.log``."""

    def __init__(self, params: dict[str, dict], namespace: str = topics.DEFAULT_NAMESPACE,
                 log_dir: Optional[Path] = None, prefer_install: bool = True, env: Optional[dict] = None,
                 nodes: Optional[Sequence[str]] = None, domain_id: Optional[int] = None) -> None:
        self.namespace = "/" + namespace.strip("/")
        self.log_dir = Path(log_dir or tempfile.mkdtemp(prefix="pcaif_graph_"))
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.params_file = write_params(self.log_dir / "params.yaml", params, self.namespace)
        self.prefer_install = prefer_install
        self.env = install_env(env) if prefer_install else dict(os.environ if env is None else env)
        if domain_id is not None:
            self.env["ROS_DOMAIN_ID"] = str(int(domain_id))
        self.env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        self.names = list(nodes or NODES)
        self.procs: dict[str, subprocess.Popen] = {}
        self.where: dict[str, str] = {}
        self._logs = {}

    def start(self) -> None:
        for name in self.names:
            pkg, exe = NODES[name]
            argv, where = node_command(pkg, exe, prefer_install=self.prefer_install)
            self.start_process(name, argv + ["--ros-args", "-r", f"__ns:={self.namespace}",
                                             "--params-file", str(self.params_file)], where)

    def start_process(self, name: str, argv: list[str], where: str = "") -> subprocess.Popen:
        log = open(self.log_dir / f"{name}.log", "wb")
        self._logs[name] = log
        p = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, env=self.env, start_new_session=True)
        self.procs[name] = p
        self.where[name] = where
        return p

    def log_tail(self, name: str, lines: int = 8) -> str:
        try:
            text = (self.log_dir / f"{name}.log").read_text(errors="replace").strip().splitlines()
        except OSError:
            return ""
        return "\n".join(text[-lines:])

    def dead(self) -> dict[str, int]:
        return {n: p.returncode for n, p in self.procs.items() if p.poll() is not None}

    def check_alive(self) -> None:
        dead = self.dead()
        if dead:
            parts = []
            for n, code in dead.items():
                why = "refused to start (bad parameter or model)" if code == 2 else f"exited with status {code}"
                parts.append(f"node {n} {why}; its log ({self.log_dir / (n + '.log')}) ends:\n{self.log_tail(n)}")
            raise NodeDied("\n".join(parts))

    def stop_one(self, name: str, timeout: float = 10.0) -> int:
        p = self.procs[name]
        if p.poll() is None:
            try:
                p.send_signal(signal.SIGINT)
                p.wait(timeout)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(5)
        log = self._logs.pop(name, None)
        if log:
            log.close()
        return p.returncode

    def stop(self, timeout: float = 10.0) -> dict[str, int]:
        """SIGINT every node (they shut down cleanly), SIGKILL after ``timeout``; exit codes."""
        for p in self.procs.values():
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        deadline = time.monotonic() + timeout
        for name, p in self.procs.items():
            try:
                p.wait(max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(5)
        for log in self._logs.values():
            log.close()
        self._logs.clear()
        return {n: p.returncode for n, p in self.procs.items()}

    def __enter__(self):
        self.start()
        return self

    def __exit__(self, *exc):
        self.stop()


@dataclass
class EpisodeResult:
    episode: int
    letter: str
    ok: bool
    steps: int = 0
    wall_s: float = 0.0
    latency_us: list = field(default_factory=list)
    reason: str = ""
    events: list = field(default_factory=list)
    signals: dict = field(default_factory=dict)  # key -> (T, k) arrays the client listened to
    lost: int = 0
    lost_by_topic: dict = field(default_factory=dict)  # listened key -> messages that did not arrive
    summary: dict = field(default_factory=dict)  # the controller's episode summary

    def tracking_error(self) -> Optional[float]:
        """Mean ‖eₜ‖ = mean ‖oᵐₜ − T(oᵛₜ)‖: how far the motor prediction is from the visual goal
        (the controller's summary; or from the listened error_sq stream)."""
        if "tracking_error" in self.summary:
            return float(self.summary["tracking_error"])
        e = self.signals.get("error_sq")
        return float(np.mean(np.sqrt(e[:, 0]))) if e is not None and len(e) else None

    def pen_error(self) -> Optional[float]:
        """Mean ‖pen − T(oᵛₜ)‖: what the arm wrote against the goal."""
        pen, goal = self.signals.get("pen"), self.signals.get("goal")
        if pen is None or goal is None or len(pen) != len(goal) or not len(pen):
            return None
        return float(np.mean(np.linalg.norm(pen - goal, axis=1)))


def _node_class():
    from rclpy.node import Node

    return Node


class GraphClient:
    """The runner's node: starts episodes and listens to the graph.

    ``listen``: topic keys whose messages are collected per step (by exact stamp) into
    :attr:`EpisodeResult.signals` (default: what the metrics need)."""

    def __init__(self, namespace: str = topics.DEFAULT_NAMESPACE, listen: Sequence[str] = (),
                 name: str = "pcaif_graph_runner", domain_id: Optional[int] = None) -> None:
        import rclpy
        from std_msgs.msg import String

        from pcaif_ros.executor import make_executor
        from pcaif_ros.qos import EVENT_QOS, STEP_QOS

        # a context of its own: its ROS domain is the one asked for, whatever else this process
        # has initialised (a leftover default context would silently put the runner elsewhere)
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        Node = _node_class()
        self.node = Node(name, namespace="/" + namespace.strip("/"), context=self.context)
        self.executor = make_executor(self.context)
        self.executor.add_node(self.node)
        self.namespace = "/" + namespace.strip("/")
        self.pub_start = self.node.create_publisher(String, topics.topic("start").name, EVENT_QOS)
        self.events: list[dict] = []
        self.begins: list[dict] = []
        self.node.create_subscription(String, topics.topic("status").name, self._on_status, EVENT_QOS)
        self.node.create_subscription(String, topics.topic("begin").name, self._on_begin, EVENT_QOS)
        self._param_clients: dict = {}
        self.listen = tuple(listen)
        self._buf: dict[str, dict[int, np.ndarray]] = {k: {} for k in self.listen}
        for key in self.listen:
            t = topics.topic(key)
            self.node.create_subscription(_msg_class(t.type), t.name, self._collector(key, t.type), STEP_QOS)

    # -- callbacks ---------------------------------------------------------------------------
    def _on_status(self, msg) -> None:
        try:
            ev = json.loads(msg.data)
        except ValueError:
            ev = {"node": "?", "event": "malformed", "reason": msg.data}
        ev["_t"] = time.monotonic()
        self.events.append(ev)

    def _on_begin(self, msg) -> None:
        try:
            self.begins.append(json.loads(msg.data))
        except ValueError:
            pass

    def _collector(self, key: str, type_: str):
        from pcaif_ros.convert import stamp_ns

        buf = self._buf[key]
        if type_.endswith("PointStamped"):
            def cb(msg):
                buf[stamp_ns(msg.header.stamp)] = np.array([msg.point.x, msg.point.y])
        elif type_.endswith("JointState"):
            def cb(msg):
                buf[stamp_ns(msg.header.stamp)] = np.array(msg.position, dtype=np.float64)
        else:
            def cb(msg):
                buf[stamp_ns(msg.header.stamp)] = msg
        return cb

    # -- helpers -------------------------------------------------------------------------------
    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while True:
            left = end - time.monotonic()
            if left <= 0:
                return
            self.executor.spin_once(timeout_sec=min(left, 0.05))

    def wait_for_graph(self, procs: Optional[GraphProcesses], timeout: float = 30.0,
                       nodes: Sequence[str] = tuple(NODES)) -> None:
        """Wait until every node of ``nodes`` is up and has matched, on its own writers and
        readers, every peer among them: each node reports its endpoints' matched counts
        (GraphNode._report_endpoints); a writer must see every reader the other nodes created on
        its topic, a reader every writer. (A step message written before its reader matched would
        be lost with volatile QoS.)"""
        deadline = time.monotonic() + timeout
        while True:
            if procs is not None:
                procs.check_alive()
            unmatched = self._unmatched_endpoints(nodes)
            if not unmatched and self.pub_start.get_subscription_count() >= 1:
                return
            if time.monotonic() > deadline:
                raise GraphError(f"the graph did not come up within {timeout} s: {'; '.join(unmatched)}")
            self.spin_for(0.05)

    def endpoint_reports(self, nodes: Sequence[str] = tuple(NODES)) -> dict[str, dict]:
        """The latest ``endpoints`` report of each node: matched readers per publisher topic and
        matched writers per subscription topic."""
        latest: dict[str, dict] = {}
        for ev in self.events:
            if ev.get("event") == "endpoints" and ev.get("node") in nodes:
                latest[ev["node"]] = ev
        return latest

    def _unmatched_endpoints(self, nodes: Sequence[str]) -> list[str]:
        latest = self.endpoint_reports(nodes)
        missing = [f"{n}: no endpoint report yet" for n in nodes if n not in latest]
        if missing:
            return missing
        readers: dict[str, set] = {}
        writers: dict[str, set] = {}
        for n, ev in latest.items():
            for name in ev["subscriptions"]:
                readers.setdefault(name, set()).add(n)
            for name in ev["publishers"]:
                writers.setdefault(name, set()).add(n)
        out = []
        for n, ev in latest.items():
            for name, count in ev["publishers"].items():
                want = len(readers.get(name, set()) - {n})
                if count < want:
                    out.append(f"{n} writes {name} to {count} of {want} readers")
            for name, count in ev["subscriptions"].items():
                want = len(writers.get(name, set()) - {n})
                if count < want:
                    out.append(f"{n} reads {name} from {count} of {want} writers")
        return out

    def set_parameters(self, node: str, values: dict, timeout: float = 15.0) -> None:
        """Set run-time (``dynamic``) parameters of one graph node, atomically, through its
        SetParametersAtomically service (what ``ros2 param set`` calls); only between episodes.
        GraphError with the node's reason when it refuses."""
        from rclpy.parameter import Parameter
        from rclpy.parameter_client import AsyncParameterClient

        if not values:
            return
        client = self._param_clients.get(node)
        if client is None:
            client = AsyncParameterClient(self.node, f"{self.namespace}/{node}")
            self._param_clients[node] = client
        deadline = time.monotonic() + timeout
        while not client.services_are_ready():
            if time.monotonic() > deadline:
                raise GraphError(f"{self.namespace}/{node}: its parameter services are not available "
                                 f"(started with PCAIF_NO_PARAM_SERVICES=1?)")
            self.spin_for(0.02)
        future = client.set_parameters_atomically([Parameter(k, value=v) for k, v in values.items()])
        while not future.done():
            if time.monotonic() > deadline:
                raise GraphError(f"{self.namespace}/{node}: no reply to setting {values} within {timeout} s")
            self.executor.spin_once(timeout_sec=0.02)
        result = future.result().result
        if not result.successful:
            raise GraphError(f"{self.namespace}/{node} refused {values}: {result.reason}")

    def run_episode(self, letter: str, index: int, procs: Optional[GraphProcesses] = None,
                    timeout: float = 30.0, need: Sequence[str] = ("arm_sim", "visual_pcrnn", "motor_pcrnn", "aif_controller")) -> EpisodeResult:
        from std_msgs.msg import String

        for buf in self._buf.values():
            buf.clear()
        first_event, first_begin = len(self.events), len(self.begins)
        self.pub_start.publish(String(data=f"{letter} {index}"))
        t0 = time.monotonic()
        done: dict[str, dict] = {}
        res = EpisodeResult(episode=index, letter=letter, ok=False)
        info = None
        while True:
            self.executor.spin_once(timeout_sec=0.02)
            if procs is not None:
                dead = procs.dead()
                if dead:
                    res.events = self.events[first_event:]
                    try:
                        procs.check_alive()
                    except NodeDied as exc:
                        res.reason = f"episode {index} ('{letter}') failed: {exc}"
                    return res
            for ev in self.events[first_event:]:
                if ev.get("episode") not in (index, None):
                    continue
                node, kind = ev.get("node"), ev.get("event")
                if kind in ("done", "summary") and node in need:
                    done[node] = ev
                elif kind == "aborted" and node == "arm_sim":
                    res.events = self.events[first_event:]
                    res.reason = ev.get("reason", "aborted")
                    others = [e.get("reason") for e in res.events if e.get("event") in ("error", "aborted")
                              and e is not ev and e.get("reason")]
                    if others:
                        res.reason += " | " + " | ".join(others)
                    return res
            if len(done) == len(need):
                break
            if time.monotonic() - t0 > timeout:
                res.events = self.events[first_event:]
                res.reason = (f"episode {index} ('{letter}') did not finish within {timeout} s; done so far: "
                              f"{sorted(done)}; events: {[e.get('reason') or e.get('event') for e in res.events]}")
                return res
        arm = done["arm_sim"]
        res.ok = True
        res.steps = int(arm["steps"])
        res.wall_s = float(arm["wall_s"])
        res.latency_us = list(arm.get("latency_us", []))
        res.events = self.events[first_event:]
        res.summary = done.get("aif_controller", {})
        # this start's begin (episode indices repeat across runs; begin and the done reports come
        # from different writers, so the begin may arrive after them)
        deadline = time.monotonic() + (5.0 if self.listen else 0.0)
        while True:
            info = next((b for b in self.begins[first_begin:] if b.get("episode") == index), None)
            if info is not None or time.monotonic() >= deadline:
                break
            self.executor.spin_once(timeout_sec=0.01)
        # collect what we listened to, in step order; count what did not arrive
        self.spin_for(0.0)
        if info is None:
            res.lost = res.steps * len(self.listen)  # without its stamps nothing can be assigned
        else:
            stamps = [info["stamp0_ns"] + t * info["dt_ns"] for t in range(info["steps"])]
            # wait for the rest while it keeps coming: a loaded machine delivers late, not never; a
            # sample dropped by a full socket buffer is resent after the writer's next heartbeat
            # (Fast DDS: every 3 s), so give up only after 10 s without any progress
            have, deadline = -1, 0.0
            while True:
                now_have = sum(len([s for s in stamps if s in self._buf[k]]) for k in self.listen)
                if now_have == len(stamps) * len(self.listen):
                    break
                if now_have > have:
                    have, deadline = now_have, time.monotonic() + 10.0
                elif time.monotonic() > deadline:
                    break
                self.executor.spin_once(timeout_sec=0.01)
            for k in self.listen:
                rows = [self._buf[k][s] for s in stamps if s in self._buf[k]]
                if len(rows) < len(stamps):
                    res.lost_by_topic[k] = len(stamps) - len(rows)
                res.lost += len(stamps) - len(rows)
                res.signals[k] = np.array(rows) if rows else np.zeros((0,))
        return res

    def close(self) -> None:
        import rclpy

        self.executor.remove_node(self.node)
        self.node.destroy_node()
        self.executor.shutdown()
        rclpy.try_shutdown(context=self.context)


def start_recorder(procs: GraphProcesses, client: "GraphClient", bag: str, namespace: str, prefer_install: bool,
                   keys: Optional[Sequence[str]] = None) -> None:
    """Start the pcaif_bag recorder as one more process of the graph, recording the graph's topics
    (``keys``: only these topic keys) into the new rosbag2 folder ``bag`` (MCAP), and wait until
    it has subscribed to all of them."""
    import importlib.util

    pkg, exe, module = RECORDER
    argv, where = node_command(pkg, exe, module, prefer_install=prefer_install)
    if where != "install" and importlib.util.find_spec(pkg) is None:
        raise GraphError("--bag needs the pcaif_bag package (its 'recorder' executable), which is not installed: "
                         "build ros_ws (scripts/build_ws.sh) or pip install -e src/pcaif_bag")
    if Path(bag).exists():
        raise GraphError(f"--bag {bag}: exists already; the recorder never overwrites a bag")
    if keys is None:
        names = [n for n, _ in topics.graph_topics(namespace)]
    else:
        names = [topics.resolve(topics.topic(k).name, namespace) for k in keys]
    pfile = write_params(procs.log_dir / "recorder_params.yaml",
                         {"pcaif_recorder": {"output": str(Path(bag).resolve()), "storage": "mcap", "topics": names}}, "")
    before = client.endpoint_reports()
    procs.start_process("pcaif_recorder", argv + ["--ros-args", "-r", "__node:=pcaif_recorder",
                                                  "--params-file", str(pfile)], where)
    deadline = time.monotonic() + 30.0
    recorded = set(names)
    while True:
        procs.check_alive()
        unmatched = [n for n in names if not any(i.node_name == "pcaif_recorder"
                                                 for i in client.node.get_subscriptions_info_by_topic(n))]
        # and every node's writer of a recorded topic has matched the recorder (its endpoint
        # report counts one reader more), so the first messages are recorded too
        now = client.endpoint_reports()
        unmatched += [f"{node}: {topic}" for node, ev in before.items() for topic, count in ev["publishers"].items()
                      if topic in recorded and now.get(node, ev)["publishers"].get(topic, 0) < count + 1]
        if not unmatched:
            return
        if time.monotonic() > deadline:
            raise GraphError(f"the recorder did not subscribe within 30 s to: {', '.join(unmatched)}")
        client.spin_for(0.05)


def _msg_class(type_: str):
    import importlib

    pkg, _, name = type_.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)
