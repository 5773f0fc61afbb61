"""``ros2 param list | get | set | describe | dump | load`` of a running node, through its
parameter services (the nodes have them unless started with ``PCAIF_NO_PARAM_SERVICES=1``).
``dump`` prints the node's parameters as ``ros2 param dump`` writes them (``/ns/node:
ros__parameters: ...``, the YAML a ``--params-file`` takes); ``load`` sets the parameters of such
a file's section for the node (its full name, or ``/**``), one line per parameter as ``ros2 param
load`` prints them. Used by ``scripts/ros2``."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from typing import Any

import yaml
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient
from rclpy.task import Future

from pcaif_ros.process import RosProcess
from pcaif_ros2cli.direct import split_ros_args

__all__ = ["param_main", "nested", "flat"]


def nested(values: dict[str, Any]) -> dict[str, Any]:
    """Dotted parameter names as nested mappings (as ``ros2 param dump`` writes them)."""
    out: dict[str, Any] = {}
    for name, value in values.items():
        *path, last = name.split(".")
        d = out
        for part in path:
            d = d.setdefault(part, {})
        d[last] = value
    return out


def flat(section: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested mappings as dotted parameter names (what a params file means)."""
    out: dict[str, Any] = {}
    for k, v in section.items():
        if isinstance(v, dict):
            out.update(flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def _section(doc: Any, node: str, path: str) -> dict[str, Any]:
    """The parameters a params file gives ``node``: its ``/**`` section, then its own (which wins)."""
    if not isinstance(doc, dict):
        raise ValueError(f"{path}: expected a mapping of node names to ros__parameters")
    out: dict[str, Any] = {}
    found = False
    for key in ("/**", node, node.lstrip("/")):
        section = doc.get(key)
        if section is None:
            continue
        if not isinstance(section, dict) or not isinstance(section.get("ros__parameters"), dict):
            raise ValueError(f"{path}: section {key!r} has no ros__parameters mapping")
        out.update(flat(section["ros__parameters"]))
        found = True
    if not found:
        raise ValueError(f"{path}: no section for {node} (nor /**); it has {', '.join(map(str, doc)) or 'none'}")
    return out


_PARAM_TYPES = {1: "boolean", 2: "integer", 3: "double", 4: "string", 5: "byte array", 6: "boolean array",
                7: "integer array", 8: "double array", 9: "string array"}


def param_main(argv: Sequence[str] | None = None) -> int:
    """``ros2 param list NODE | get NODE NAME | set NODE NAME VALUE | describe NODE NAME | dump NODE
    | load NODE FILE``, through the node's parameter services; VALUE is YAML (as ``ros2 param
    set``). Exit 1 when the node refuses (the reason is printed), 2 on bad usage or when the node
    is not found."""

    p = argparse.ArgumentParser(prog="ros2 param", description="parameters of a running node")
    sub = p.add_subparsers(dest="verb", required=True)
    for verb in ("list", "get", "set", "describe", "dump", "load"):
        q = sub.add_parser(verb)
        q.add_argument("node", help="fully qualified node name, e.g. /pcaif/aif_controller")
        if verb == "load":
            q.add_argument("parameter_file", help="a params file (YAML as ros2 param dump writes it)")
        elif verb not in ("list", "dump"):
            q.add_argument("name")
        if verb == "set":
            q.add_argument("value", help="YAML value, e.g. 0.02, true, '[1.0, 2.0]'")
        q.add_argument("--timeout", type=float, default=5.0, help="seconds to wait for the node (5)")
    own, ros_args = split_ros_args(argv or [])
    a = p.parse_args(own)
    load: dict[str, Any] = {}
    if a.verb == "load":  # the file is read before anything starts
        try:
            with open(a.parameter_file) as f:
                load = _section(yaml.safe_load(f), a.node, a.parameter_file)
        except (OSError, yaml.YAMLError, ValueError) as exc:
            print(f"ros2 param load: {' '.join(str(exc).split())}", file=sys.stderr)
            return 1
    proc = RosProcess(ros_args, watch_parent=False)  # SIGINT / SIGTERM end its waits
    node = proc.node(f"_ros2cli_{os.getpid()}")  # hidden, as the real CLI's node: not in `ros2 node list`
    try:

        client = AsyncParameterClient(node, a.node)
        if not client.wait_for_services(timeout_sec=a.timeout):
            print(f"ros2 param: node {a.node} not found (no parameter services within {a.timeout} s)", file=sys.stderr)
            return 2

        def wait(future: Future) -> Any:
            proc.spin(until=future.done, timeout=a.timeout)
            if not future.done():
                raise TimeoutError(f"{a.node} did not answer within {a.timeout} s")
            return future.result()

        if a.verb == "list":
            for name in sorted(wait(client.list_parameters()).result.names):
                print(f"  {name}")
        elif a.verb == "dump":
            names = sorted(wait(client.list_parameters()).result.names)
            values = wait(client.get_parameters(names)).values
            params = {n: parameter_value_to_python(v) for n, v in zip(names, values)}
            print(yaml.safe_dump({a.node: {"ros__parameters": nested(params)}}, default_flow_style=False), end="")
        elif a.verb == "load":
            results = wait(client.set_parameters([Parameter(k, value=v) for k, v in load.items()])).results
            failed = 0
            for name, result in zip(load, results):
                if result.successful:
                    print(f"Set parameter {name} successful")
                else:
                    failed += 1
                    print(f"Set parameter {name} failed: {result.reason}")
            if failed:
                return 1
        elif a.verb == "get":
            values = wait(client.get_parameters([a.name])).values
            if not values or values[0].type == 0:
                print(f"ros2 param: parameter {a.name} not set on {a.node}", file=sys.stderr)
                return 1
            v = values[0]
            print(f"{_PARAM_TYPES.get(v.type, v.type).capitalize()} value is: {parameter_value_to_python(v)}")
        elif a.verb == "describe":
            d = wait(client.describe_parameters([a.name])).descriptors
            if not d or not d[0].name:
                print(f"ros2 param: parameter {a.name} not declared on {a.node}", file=sys.stderr)
                return 1
            d = d[0]
            kind = d.type
            if d.dynamic_typing:  # the type of the current value (a double parameter also takes integers)
                kind = wait(client.get_parameters([a.name])).values[0].type
            print(f"Parameter name: {d.name}\n  Type: {_PARAM_TYPES.get(kind, kind)}\n  Description: {d.description}")
            if d.additional_constraints:
                print(f"  Constraints: {d.additional_constraints}")
            print(f"  Read only: {str(d.read_only).lower()}")
        else:
            value = yaml.safe_load(a.value)
            result = wait(client.set_parameters([Parameter(a.name, value=value)])).results[0]
            if not result.successful:
                print(f"Setting parameter failed: {result.reason}", file=sys.stderr)
                return 1
            print("Set parameter successful")
    except TimeoutError as exc:
        print(f"ros2 param: {exc}", file=sys.stderr)
        return 2
    finally:
        proc.close()
    return 0
