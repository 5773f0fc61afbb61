"""One source for every default: the parameters each node declares (read from the node itself,
built in-process with rclpy and no params file) agree with its ``config/*.yaml``, with the core's
configuration classes that the in-process runner uses, and with the CLI defaults that mean the
same thing (``pcaif train-visual`` / ``train-motor``, ``pcaif graph run``)."""

from __future__ import annotations

import argparse
import importlib
import os
from pathlib import Path

import pytest
import yaml

from pcaif_model.arm import ArmConfig
from pcaif_model.controller import ControllerConfig
from pcaif_model.episode import PerturbationConfig
from pcaif_apps.training import MotorTrainingConfig, VisualTrainingConfig
from pcaif_graph.processes import NODES
from pcaif_ros import topics

pytestmark = pytest.mark.graph

ROOT = Path(__file__).resolve().parents[1]
RCLPY_OWN = {"use_sim_time", "start_type_description_service"}  # declared by rclpy for every node


def _config(node: str) -> dict:
    pkg = NODES[node][0]
    doc = yaml.safe_load((ROOT / "src" / pkg / "config" / f"{node}.yaml").read_text())
    assert list(doc) == [f"/**/{node}"], doc.keys()
    return doc[f"/**/{node}"]["ros__parameters"]


@pytest.fixture(scope="module")
def declared() -> dict[str, dict]:
    """node name -> {parameter: default}, from each node class built with no parameter given."""
    import rclpy

    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    classes = {"visual_pcrnn": "VisualPCRNNNode", "motor_pcrnn": "MotorPCRNNNode",
               "aif_controller": "AIFControllerNode", "arm_sim": "ArmSimNode"}
    out: dict[str, dict] = {}
    rclpy.init(args=["--ros-args", "-r", "__ns:=/pcaif_defaults_test"])
    try:
        for name, (pkg, exe) in NODES.items():
            cls = getattr(importlib.import_module(f"{pkg}.{exe}"), classes[name])
            node = cls()
            try:
                out[name] = {k: p.value for k, p in node._parameters.items() if k not in RCLPY_OWN}
            finally:
                node.destroy_node()
    finally:
        rclpy.try_shutdown()
    return out


def test_config_files_hold_every_declared_default(declared):
    for name, params in declared.items():
        cfg = _config(name)
        assert set(cfg) == set(params), (name, set(cfg) ^ set(params))
        for k, v in params.items():
            want = [float(x) for x in cfg[k]] if isinstance(v, list) else cfg[k]
            if isinstance(v, float):
                want = float(want)  # a YAML integer for a double parameter is accepted as the double
            assert want == v and type(want) is type(v), (name, k, cfg[k], v)


def test_node_defaults_are_the_core_defaults(declared):
    ctl, pert, arm = ControllerConfig(), PerturbationConfig(), ArmConfig()
    motor, visual = MotorTrainingConfig(), VisualTrainingConfig()
    c = declared["aif_controller"]
    assert (c["alpha_m"], c["threshold"], c["iterations"], c["scale"], c["rotation"]) == \
        (ctl.alpha_m, ctl.threshold, ctl.iterations, ctl.scale, ctl.rotation)
    assert (c["weighting"], c["precision_tau"], c["precision_prior_variance"], c["precision_prior_weight"]) == \
        (ctl.weighting.value, ctl.precision.tau, ctl.precision.prior_variance, ctl.precision.prior_weight)
    a = declared["arm_sim"]
    assert (a["sigma2"], a["t0"], a["seed"], a["perturbation"]) == (pert.sigma2, pert.t0, pert.seed, pert.kind)
    for node in ("aif_controller", "arm_sim"):
        p = declared[node]
        assert (tuple(p["link_lengths"]), tuple(p["base"]), tuple(p["joint_offsets"]), p["joint_scale"]) == \
            (arm.link_lengths, arm.base, arm.joint_offsets, arm.joint_scale), node
    m = declared["motor_pcrnn"]
    assert (m["alpha_h"], m["lr_out"], m["lr_rec"]) == (motor.alpha_h, motor.lr_out, motor.lr_rec)
    v = declared["visual_pcrnn"]
    assert (v["lr_out"], v["lr_rec"]) == (visual.lr_out, visual.lr_rec)
    assert v["alpha_h"] == 0.0 and m["model"] == v["model"] == ""  # the visual model runs free; shipped models


def test_cli_defaults_are_the_core_defaults(declared):
    from pcaif_apps.cli import build_parser

    parser = build_parser()
    tm = parser.parse_args(["train-motor", "--visual", "v.npz", "--out", "m.npz"])
    motor = MotorTrainingConfig()
    assert (tm.alpha_h, tm.alpha_m, tm.threshold, tm.lr_out, tm.lr_rec) == \
        (motor.alpha_h, motor.alpha_m, motor.threshold, motor.lr_out, motor.lr_rec)
    assert tm.alpha_m == declared["aif_controller"]["alpha_m"]
    assert tm.threshold == declared["aif_controller"]["threshold"]
    tv = parser.parse_args(["train-visual", "--out", "v.npz"])
    visual = VisualTrainingConfig()
    assert (tv.alpha_h, tv.lr_out, tv.lr_rec) == (visual.alpha_h, visual.lr_out, visual.lr_rec)

    from pcaif_graph.cli import add_arguments

    g = argparse.ArgumentParser()
    add_arguments(g)
    run = g.parse_args(["run", "--letters", "a"])
    assert run.namespace == topics.DEFAULT_NAMESPACE
    assert run.steps is None and run.schedule is None  # the nodes' own defaults apply
    help_steps = next(a.help for a in g._subparsers._group_actions[0].choices["run"]._actions if a.dest == "steps")
    assert f"default {declared['arm_sim']['steps']}" in help_steps
