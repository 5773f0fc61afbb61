"""The parameters ``pcaif graph run`` gives its nodes, all checked before anything starts (a
usage error, exit 2): the ``--params`` file (:mod:`pcaif_graph.params_file`), then the options and
``--set`` (unknown nodes and parameters named with the closest valid name, values checked as the
nodes check them: :mod:`pcaif_graph.node_parameters`), the model files and the letters they
know; which nodes this process starts (``--nodes``)."""

from __future__ import annotations

import argparse
import functools
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

from pcaif_graph.node_parameters import check_name, check_parameter, node_specs
from pcaif_graph.params_file import merge_user_params
from pcaif_graph.processes import NODES
from pcaif_model.data import ALPHABET
from pcaif_model.models import ModelFile, load_model
from pcaif_model.paths import default_model
from pcaif_ros.clocked_body import check_control_grid
from pcaif_ros.node_parameters import NODE_PARAMETERS_OF_RCLPY

__all__ = ["build_params", "split_nodes", "read_model"]


def split_nodes(args: argparse.Namespace) -> tuple[list[str], list[str]]:
    """(the nodes this process starts, the nodes of the graph that run elsewhere): ``--nodes``
    (default: all four). A graph split across processes or hosts needs one ``--run-id`` for all
    its parts (the nodes act only on starts carrying theirs)."""
    here = list(args.nodes or NODES)
    unknown = sorted(set(here) - set(NODES))
    if unknown or not here:
        raise ValueError(f"--nodes takes names among {', '.join(NODES)}, got {','.join(here) or 'none'}")
    peers = [n for n in NODES if n not in here]
    if peers and not args.run_id:
        raise ValueError(f"--nodes {','.join(here)} leaves {', '.join(peers)} to another process or host: give every "
                         "part of the graph the same --run-id ID")
    return here, peers


def _yaml_value(text: str) -> Any:
    """A --set value as the node will get it; NaN and infinities (``nan``, ``.inf``, …) refused
    here, before any node starts."""
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ValueError(f"not a YAML value ({str(exc).splitlines()[0]})") from None
    number = value
    if isinstance(value, str):
        try:
            number = float(value)
        except ValueError:
            return value
    if isinstance(number, float) and not math.isfinite(number):
        raise ValueError(f"the value must be a finite number, got {text!r}")
    return value


@functools.lru_cache(maxsize=8)
def _read_model(path: str, kind: str, stamp: tuple[int, int]) -> ModelFile:
    return load_model(path, kind=kind)


def read_model(path: str, kind: str) -> ModelFile:
    """A model file read once per run start (build_params checks each file, the letter check and
    the recognition metrics read them again); a file rewritten in between is read anew."""
    try:
        st = os.stat(path)
    except OSError:
        return load_model(path, kind=kind)  # the clear error of a missing file
    return _read_model(str(path), kind, (st.st_mtime_ns, st.st_size))


def build_params(args: argparse.Namespace) -> dict[str, dict[str, Any]]:
    """Per-node parameters: the --params file, then the options (options win)."""

    per = merge_user_params(args.params, {n: (*node_specs(n), *NODE_PARAMETERS_OF_RCLPY) for n in NODES})
    for kind, opt, node in (("visual", args.visual, "visual_pcrnn"), ("motor", args.motor, "motor_pcrnn")):
        if opt:
            per[node]["model"] = str(Path(opt).resolve())
        elif not per[node].get("model"):
            per[node]["model"] = str(default_model(kind, args.letters))
        path = per[node]["model"]
        read_model(path, kind)  # a clear error now, not a node refusing to start later
    motor = read_model(per["motor_pcrnn"]["model"], "motor")
    if motor.arm is not None:
        for node in ("aif_controller", "arm_sim"):
            for k, v in motor.arm.to_dict().items():
                per[node].setdefault(k, [float(x) for x in v] if isinstance(v, (list, tuple)) else float(v))
    if args.recognize:
        if args.learn in ("visual", "both"):
            raise ValueError("--recognize runs the visual node in mode infer; it cannot also --learn visual")
        per["visual_pcrnn"]["mode"] = "infer"
        per["aif_controller"]["alpha_m"] = 0.0  # the writing is the motor network's own
    if args.learn in ("motor", "both"):
        per["motor_pcrnn"]["mode"] = "learn"
    if args.learn in ("visual", "both"):
        per["visual_pcrnn"]["mode"] = "learn"
    if args.schedule:
        for n in ("motor_pcrnn", "visual_pcrnn"):
            per[n]["schedule"] = args.schedule
    if args.save_motor:
        per["motor_pcrnn"]["save_model"] = str(Path(args.save_motor).resolve())
    if args.save_visual:
        per["visual_pcrnn"]["save_model"] = str(Path(args.save_visual).resolve())
    if args.steps is not None:
        if args.steps <= 0:
            raise ValueError(f"--steps must be > 0, got {args.steps}")
        per["arm_sim"]["steps"] = int(args.steps)
    clock, step_period = getattr(args, "clock", None), getattr(args, "step_period", None)
    if clock:
        for n in NODES:
            per[n]["clock"] = clock
    if step_period is not None:
        per["arm_sim"]["step_period"] = step_period  # checked below, as the node checks it
    priority = getattr(args, "thread_priority", None)
    if priority is not None:
        for n in NODES:
            per[n]["thread_priority"] = priority  # checked below, as the nodes check it
    for item in args.set:
        key, sep, value = item.partition("=")
        node, dot, name = key.partition(".")
        if not sep or not dot:
            raise ValueError(f"--set wants NODE.PARAM=VALUE with NODE one of {', '.join(per)}, got {item!r}")
        check_name(node, name, f"--set {item}")
        try:
            per[node][name] = check_parameter(node, name, _yaml_value(value), f"--set {item}")
        except ValueError as exc:
            raise ValueError(str(exc) if str(exc).startswith("--set") else f"--set {item}: {exc}") from None
    for node, values in per.items():  # every value as the node will check it: a bad one stops us here
        for name, value in values.items():
            values[name] = check_parameter(node, name, value, f"--params {args.params}" if args.params else "options")
    arm, arm_specs = per["arm_sim"], node_specs("arm_sim")
    if arm.get("clock", arm_specs["clock"].default) == "realtime":  # as the arm checks it at its start
        check_control_grid(float(arm.get("step_period", arm_specs["step_period"].default)),
                           float(arm.get("control_rate", arm_specs["control_rate"].default)))
    _check_letters(args.letters, per)
    return per


def _check_letters(letters: Sequence[str], per: dict[str, dict[str, Any]]) -> None:
    """Every letter asked for is one the models know (in mode infer the visual model need not
    know it: it tells which of its letters it sees)."""
    foreign = sorted(set(letters) - set(ALPHABET))
    if foreign:
        raise ValueError(f"letters {''.join(foreign)} are not letters of the data set (it has the 20 letters {ALPHABET})")
    checks = [("motor", "motor_pcrnn")]
    if per["visual_pcrnn"].get("mode", "predict") != "infer":
        checks.append(("visual", "visual_pcrnn"))
    for kind, node in checks:
        mf = read_model(per[node]["model"], kind)
        missing = sorted(set(letters) - set(mf.letters))
        if missing:
            raise ValueError(f"letters {''.join(missing)} are not among the {kind} model's {''.join(mf.letters)} "
                             f"({per[node]['model']}); pass --{kind} MODEL")
