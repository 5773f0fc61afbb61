"""The graph's nodes as child processes: where each is started from (the colcon install space
``ros_ws/install`` when built, else ``python -m <package>.<package>``), their environment, logs,
liveness and clean shutdown.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
import uuid
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import IO, Any

from pcaif_graph.cpu_placement import Placement, place
from pcaif_graph.namespace_lease import NamespaceLease
from pcaif_graph.params_file import write_params
from pcaif_ros import topics
from pcaif_ros.dds_profile import with_dds_profile
from pcaif_ros.lifetime import DUMP_SIGNAL, adopt

__all__ = ["NODES", "RECORDER", "BRIDGE", "EPISODE_SERVER", "OBSERVER_NODES", "GraphError", "NodeDied", "kill_with_stacks", "project_root", "install_dir", "install_env", "node_command",
           "stale_install", "GraphProcesses"]

# node name -> (package, executable)
NODES = {
    "visual_pcrnn": ("visual_pcrnn_node", "visual_pcrnn_node"),
    "motor_pcrnn": ("motor_pcrnn_node", "motor_pcrnn_node"),
    "aif_controller": ("aif_controller_node", "aif_controller_node"),
    "arm_sim": ("arm_sim_node", "arm_sim_node"),
}


RECORDER = ("pcaif_bag", "recorder", "pcaif_bag.recorder")
BRIDGE = ("pcaif_viz", "bridge", "pcaif_viz.bridge")  # the live view (Foxglove WebSocket)
EPISODE_SERVER = ("pcaif_graph", "episode_server", "pcaif_graph.episode_server")  # the write action
# node names of the observers (recorder, live view bridge) as the runner or their own defaults
# name them: they read the graph's topics (episode/start included) without being part of a graph
OBSERVER_NODES = ("pcaif_recorder", "pcaif_bag_recorder", "pcaif_viz")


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
        if (d / "ros_ws").is_dir() and (d / "src" / "pcaif_apps").is_dir():
            return d
    return Path.cwd()


def install_dir() -> Path:
    return Path(os.environ.get("PCAIF_INSTALL", project_root() / "ros_ws" / "install"))


def _site_packages(prefix: Path) -> list[str]:
    return [str(p) for p in sorted(prefix.glob("lib/python3*/site-packages"))]


def install_env(env: Mapping[str, str] | None = None) -> dict[str, str]:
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


def node_command(package: str, executable: str, module: str | None = None, prefer_install: bool = True) -> tuple[list[str], str]:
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


def _domain_of(env: Mapping[str, str]) -> int:
    """The ROS domain id the processes will use (0 when unset or not a number: the nodes refuse
    a bad one themselves)."""
    text = env.get("ROS_DOMAIN_ID", "").strip()
    return int(text) if text.isdigit() else 0


def kill_with_stacks(p: subprocess.Popen[Any]) -> None:
    """Kill a process that did not stop when asked, first asking it for every thread's stack
    (:data:`~pcaif_ros.lifetime.DUMP_SIGNAL`, into its log): where it hung."""
    with contextlib.suppress(ProcessLookupError):
        p.send_signal(DUMP_SIGNAL)
        with contextlib.suppress(subprocess.TimeoutExpired):
            p.wait(1.0)
    if p.poll() is None:
        p.kill()
        p.wait(5)


class GraphProcesses:
    """The four nodes as child processes (own session each, so Ctrl-C reaches the runner first and
    it shuts the graph down in order). Output goes to ``log_dir/<node>.log``.

    ``run_id`` (default: a fresh uuid4 hex) is written into every node's parameters: the nodes act
    only on ``episode/start`` / ``episode/begin`` messages carrying it (give the same id to the
    :class:`~pcaif_graph.client.GraphClient`); "" makes nodes that accept any runner.

    ``placement`` pins each node's process to CPUs (its ``cpu_affinity`` parameter, unless it has
    its own; :mod:`pcaif_graph.cpu_placement`); the default spreads the lockstep's nodes over the
    CPUs and leaves real-time ones where the kernel puts them. ``cpu_affinity`` holds what each
    node got ("": any CPU)."""

    def __init__(self, params: Mapping[str, Mapping[str, Any]], namespace: str = topics.DEFAULT_NAMESPACE,
                 log_dir: Path | None = None, prefer_install: bool = True, env: Mapping[str, str] | None = None,
                 nodes: Sequence[str] | None = None, domain_id: int | None = None,
                 run_id: str | None = None, placement: Placement | None = None) -> None:
        self.namespace = "/" + namespace.strip("/")
        self.log_dir = Path(log_dir or tempfile.mkdtemp(prefix="pcaif_graph_"))
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.run_id = uuid.uuid4().hex if run_id is None else run_id
        self.names = list(nodes or NODES)
        self.prefer_install = prefer_install
        self.env = install_env(env) if prefer_install else dict(os.environ if env is None else env)
        if domain_id is not None:
            self.env["ROS_DOMAIN_ID"] = str(int(domain_id))
        given = {n: {**v, "run_id": self.run_id} if n in NODES else v for n, v in params.items()}
        per_node = place({**{n: {} for n in self.names}, **given}, placement, names=self.names,
                         first=_domain_of(self.env))
        self.cpu_affinity = {n: str(per_node[n].get("cpu_affinity", "")) for n in self.names}
        self.params_file = write_params(self.log_dir / "params.yaml", per_node, self.namespace)
        self.env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        with_dds_profile(self.env, self.log_dir)  # 0.1 s heartbeats: quick resends and quick shutdowns
        self.procs: dict[str, subprocess.Popen[bytes]] = {}
        self.where: dict[str, str] = {}
        self._logs: dict[str, IO[bytes]] = {}
        self._last: set[str] = set()  # stopped after the others (stop_last)
        self._lease: NamespaceLease | None = None  # held until the graph has stopped (hold)

    def start(self) -> None:
        for name in self.names:
            pkg, exe = NODES[name]
            argv, where = node_command(pkg, exe, prefer_install=self.prefer_install)
            self.start_process(name, argv + ["--ros-args", "-r", f"__ns:={self.namespace}",
                                             "--params-file", str(self.params_file)], where)

    def start_process(self, name: str, argv: list[str], where: str = "",
                      stop_last: bool = False) -> subprocess.Popen[bytes]:
        """Start one more process of the graph; ``stop_last``: stop it after all the others (see :meth:`stop`)."""
        log = open(self.log_dir / f"{name}.log", "wb")  # open while the process runs: closed by stop()  # noqa: SIM115
        self._logs[name] = log
        adopt(self.env)  # it ends with the process that starts it, even if that one is killed
        p = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, env=self.env, start_new_session=True)
        self.procs[name] = p
        self.where[name] = where
        if stop_last:
            self._last.add(name)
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
                kill_with_stacks(p)
        log = self._logs.pop(name, None)
        if log:
            log.close()
        return p.returncode

    def stop(self, timeout: float = 10.0, last_timeout: float = 60.0) -> dict[str, int]:
        """SIGINT every node (they shut down cleanly), SIGKILL after ``timeout``; exit codes. The
        processes started with ``stop_last`` (the recorder) are stopped after the others have
        exited (SIGKILL after ``last_timeout``: a large bag takes a while to finalise): a stopping
        node first waits for its last messages to be acknowledged, so the recorder still receives
        what was in flight. A stop is not interrupted: SIGINT and SIGTERM are ignored meanwhile (in
        the main thread), since a second Ctrl-C would leave nodes running. The namespace's lease
        (:meth:`hold`) is let go last."""
        main = threading.current_thread() is threading.main_thread()
        previous = {sig: signal.signal(sig, signal.SIG_IGN) for sig in (signal.SIGINT, signal.SIGTERM)} if main else {}
        try:
            self._stop_wave([n for n in self.procs if n not in self._last], timeout)
            self._stop_wave([n for n in self.procs if n in self._last], last_timeout)
            for log in self._logs.values():
                log.close()
            self._logs.clear()
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)
            if self._lease is not None:
                self._lease.release()
                self._lease = None
        return {n: p.returncode for n, p in self.procs.items()}

    def hold(self, lease: NamespaceLease | None) -> None:
        """Keep the namespace's lease (:mod:`~pcaif_graph.namespace_lease`) until the graph has stopped."""
        self._lease = lease

    def _stop_wave(self, names: list[str], timeout: float) -> None:
        procs = [self.procs[n] for n in names]
        for p in procs:
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        deadline = time.monotonic() + timeout
        for p in procs:
            try:
                p.wait(max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                kill_with_stacks(p)

    def __enter__(self) -> GraphProcesses:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()
