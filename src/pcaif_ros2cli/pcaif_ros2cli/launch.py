"""``ros2 launch <package> <file.launch.xml> [name:=value ...]``: the XML launch files of this
project (ros2 launch is not on PyPI), with the parts of the XML front end they use: ``<arg name
default description>``, ``<node pkg exec name namespace output>`` with ``<param from="FILE"/>``
and ``<param name value/>``, and the substitutions ``$(var NAME)`` and ``$(find-pkg-share PKG)``.

Each node runs from the install space (``lib/<pkg>/<exec>``) with its name, namespace and
parameters (the files first, then the values, which win), its output prefixed ``[<exec>-<i>]`` as
ros2 launch does. Ctrl-C (or SIGTERM) stops every node with SIGINT and waits for it; when one node
exits, the others are stopped too and the exit status is that node's. An argument the file does
not declare, a missing file or an unknown package is refused before anything starts (exit 2)."""

from __future__ import annotations

import argparse
import os
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import yaml

from pcaif_graph.processes import install_dir

__all__ = ["LaunchError", "LaunchNode", "read_launch", "main"]

STOP_TIMEOUT = 10.0  # s a node gets to end after SIGINT before it is killed


class LaunchError(Exception):
    """A launch file that cannot run as asked (the message names the problem)."""


@dataclass
class LaunchNode:
    pkg: str
    exec: str
    name: str
    namespace: str
    param_files: list[str] = field(default_factory=list)
    params: dict[str, Any] = field(default_factory=dict)


def _install() -> Path:
    return install_dir()


def _share(pkg: str) -> Path:
    share = _install() / pkg / "share" / pkg
    if not share.is_dir():
        raise LaunchError(f"package '{pkg}' not found in {_install()} (build it: scripts/build_ws.sh)")
    return share


def _substitute(text: str, args: dict[str, str]) -> str:
    def sub(m: re.Match[str]) -> str:
        kind, _, value = m.group(1).partition(" ")
        if kind == "var":
            return args[value]
        if kind == "find-pkg-share":
            return str(_share(value))
        raise LaunchError(f"substitution $({m.group(1)}) is not supported here (var, find-pkg-share)")
    return re.sub(r"\$\(([^)]*)\)", sub, text)


def read_launch(path: Path, given: dict[str, str]) -> tuple[dict[str, str], list[LaunchNode]]:
    """(the arguments with their values, the nodes) of a launch file; LaunchError on bad input."""
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise LaunchError(f"cannot read {path}: {exc}") from None
    declared = {a.get("name", ""): a.get("default") for a in root.findall("arg")}
    unknown = sorted(set(given) - set(declared))
    if unknown:
        raise LaunchError(f"{path.name} has no argument {', '.join(unknown)}; its arguments: "
                          + ", ".join(f"{k} (default '{v}')" for k, v in declared.items()))
    values = {k: given.get(k, v) for k, v in declared.items()}
    missing = [k for k, v in values.items() if v is None]
    if missing:
        raise LaunchError(f"{path.name} needs the argument(s) {', '.join(missing)} (name:=value)")
    args = {k: str(v) for k, v in values.items()}
    nodes = []
    for n in root.findall("node"):
        node = LaunchNode(pkg=n.get("pkg", ""), exec=n.get("exec", ""), name=_substitute(n.get("name", ""), args),
                          namespace=_substitute(n.get("namespace", "/"), args))
        for p in n.findall("param"):
            if p.get("from"):
                node.param_files.append(_substitute(p.get("from", ""), args))
            else:
                text = _substitute(p.get("value", ""), args)
                node.params[p.get("name", "")] = yaml.safe_load(text) if text.strip() else ""
        nodes.append(node)
    return args, nodes


def _command(node: LaunchNode, tmp: Path) -> list[str]:
    exe = _install() / node.pkg / "lib" / node.pkg / node.exec
    if not os.access(exe, os.X_OK):
        raise LaunchError(f"package '{node.pkg}' has no executable '{node.exec}' ({exe})")
    for f in node.param_files:
        if not Path(f).is_file():
            raise LaunchError(f"node {node.name}: parameters file {f} does not exist")
    argv = [str(exe), "--ros-args", "-r", f"__node:={node.name}", "-r", f"__ns:={node.namespace}"]
    for f in node.param_files:
        argv += ["--params-file", f]
    if node.params:
        values = tmp / f"{node.name}.yaml"
        values.write_text(yaml.safe_dump({f"{node.namespace.rstrip('/')}/{node.name}": {"ros__parameters": node.params}}))
        argv += ["--params-file", str(values)]
    return argv


def _pump(stream: IO[bytes], prefix: str) -> None:
    for line in iter(stream.readline, b""):
        sys.stdout.write(f"{prefix} {line.decode(errors='replace')}")
        sys.stdout.flush()


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="ros2 launch", description="Run a launch file")
    p.add_argument("package_name", help="Name of the ROS package which contains the launch file")
    p.add_argument("launch_file_name", help="Name of the launch file")
    p.add_argument("launch_arguments", nargs="*", help="Arguments to the launch file; '<name>:=<value>'")
    p.add_argument("-s", "--show-args", "--show-arguments", action="store_true",
                   help="Show arguments that may be given to the launch file")
    a = p.parse_args(argv)
    given = {}
    for item in a.launch_arguments:
        name, sep, value = item.partition(":=")
        if not sep or not name:
            p.error(f"launch arguments are name:=value, got {item!r}")
        given[name] = value
    try:
        path = _share(a.package_name) / "launch" / a.launch_file_name
        if not path.is_file():
            found = sorted(f.name for f in (path.parent.glob("*.launch.xml") if path.parent.is_dir() else []))
            raise LaunchError(f"file '{a.launch_file_name}' was not found in the share directory of package "
                              f"'{a.package_name}' ({path.parent}); it has: {', '.join(found) or 'none'}")
        if a.show_args:
            root = ET.parse(path).getroot()
            print("Arguments (pass arguments as '<name>:=<value>'):\n")
            for arg in root.findall("arg"):
                print(f"    '{arg.get('name')}':\n        {arg.get('description', '')}\n"
                      f"        (default: '{arg.get('default')}')\n")
            return 0
        _, nodes = read_launch(path, given)
        tmp = Path(tempfile.mkdtemp(prefix="pcaif_launch_"))
        commands = [_command(n, tmp) for n in nodes]
    except LaunchError as exc:
        print(f"ros2 launch: {exc}", file=sys.stderr)
        return 2
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    procs, pumps = [], []
    for i, (node, cmd) in enumerate(zip(nodes, commands), start=1):
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True)
        print(f"[INFO] [{node.exec}-{i}]: process started with pid [{proc.pid}]", flush=True)
        t = threading.Thread(target=_pump, args=(proc.stdout, f"[{node.exec}-{i}]"), daemon=True)
        t.start()
        procs.append((f"{node.exec}-{i}", proc))
        pumps.append(t)
    code = 0
    while not stop.is_set():
        ended = [(n, pr) for n, pr in procs if pr.poll() is not None]
        if ended:
            name, proc = ended[0]
            code = proc.returncode
            print(f"[{'INFO' if code == 0 else 'ERROR'}] [{name}]: process has finished cleanly [pid {proc.pid}]"
                  if code == 0 else f"[ERROR] [{name}]: process has died [pid {proc.pid}, exit code {code}]", flush=True)
            break
        time.sleep(0.1)
    for _, proc in procs:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
    deadline = time.monotonic() + STOP_TIMEOUT
    for name, proc in procs:
        try:
            proc.wait(max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)
            print(f"[ERROR] [{name}]: killed after {STOP_TIMEOUT:g} s", flush=True)
    for t in pumps:
        t.join(2)
    return code


if __name__ == "__main__":
    raise SystemExit(main())
