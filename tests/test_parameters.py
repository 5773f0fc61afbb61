"""One source for every parameter (``pcaif_model.parameters``): the generated files are what the
generator writes now, the nodes declare exactly their dataclass with its descriptors, a value is
checked the same way everywhere, and the command line refuses unknown names and bad values before
anything starts, naming the closest valid name (exit 2)."""

from __future__ import annotations

import argparse
import math
import os
import re
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import pytest

from pcaif_apps.cli import MOTOR_OPTIONS, build_parser, main
from pcaif_graph.node_parameters import NODE_PARAMETERS, check_parameter
from pcaif_graph.parameter_docs import generated_files
from pcaif_graph.processes import NODES
from pcaif_model.parameters import check_value, like, parameter, spec_of, specs
from pcaif_model.training_config import MotorTrainingConfig, VisualTrainingConfig

from graph_util import assert_nothing_left

pytestmark = pytest.mark.unit

ROOT = Path(__file__).resolve().parents[1]


def test_the_committed_config_files_and_docs_tables_are_what_the_generator_writes():
    for path, text in generated_files(ROOT).items():
        assert path.read_text() == text, f"{path.relative_to(ROOT)} is out of date: run scripts/gen_params.py"


@pytest.mark.graph  # an rclpy context of its own
def test_a_generated_config_file_is_what_the_node_declares(tmp_path):
    """Every node's parameters built in-process with rclpy: the names, defaults, read-only flags and
    ranges of its declarations are its dataclass's, and its config/*.yaml holds the same defaults."""
    import importlib

    import rclpy
    import yaml

    from pcaif_ros.node_parameters import NODE_PARAMETERS_OF_RCLPY

    classes = {"visual_pcrnn": "VisualPCRNNNode", "motor_pcrnn": "MotorPCRNNNode",
               "aif_controller": "AIFControllerNode", "arm_sim": "ArmSimNode"}
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    rclpy.init(args=["--ros-args", "-r", "__ns:=/pcaif_parameters_test"])
    try:
        for name, (pkg, exe) in NODES.items():
            node = getattr(importlib.import_module(f"{pkg}.{exe}"), classes[name])()
            try:
                got = {k: p for k, p in node._parameters.items() if k not in NODE_PARAMETERS_OF_RCLPY}
                want = {s.name: s for s in specs(NODE_PARAMETERS[name])}
                assert list(got) == list(want), name
                cfg = yaml.safe_load((ROOT / "src" / pkg / "config" / f"{name}.yaml").read_text())
                cfg = cfg[f"/**/{name}"]["ros__parameters"]
                for k, s in want.items():
                    value = got[k].value
                    assert value == s.default == cfg[k] and type(value) is type(cfg[k]), (name, k)
                    d = node.describe_parameter(k)
                    assert d.read_only is (not s.dynamic) and d.description == s.description, (name, k)
                    if s.kind == "double":
                        assert (d.floating_point_range[0].from_value, d.floating_point_range[0].to_value) == \
                            (s.range.lo, s.range.hi), (name, k)
            finally:
                node.destroy_node()
    finally:
        rclpy.try_shutdown()


def test_the_nodes_take_the_models_defaults():
    """What the in-process runner and offline training use is what the nodes start with (the
    visual node's learning rates come from the training recipe like the motor node's)."""
    from pcaif_model.arm import ArmConfig
    from pcaif_model.controller import ControllerConfig
    from pcaif_model.episode import PerturbationConfig

    v, m = asdict(NODE_PARAMETERS["visual_pcrnn"]()), asdict(NODE_PARAMETERS["motor_pcrnn"]())
    c, a = asdict(NODE_PARAMETERS["aif_controller"]()), asdict(NODE_PARAMETERS["arm_sim"]())
    assert (v["lr_out"], v["lr_rec"]) == (VisualTrainingConfig().lr_out, VisualTrainingConfig().lr_rec) == (0.1, 3.0)
    assert (m["lr_out"], m["lr_rec"], m["alpha_h"]) == (0.3, 100.0, 1e-4) == \
        (MotorTrainingConfig().lr_out, MotorTrainingConfig().lr_rec, MotorTrainingConfig().alpha_h)
    assert c["alpha_m"] == ControllerConfig().alpha_m == 1 / 24 and c["precision_tau"] == 10.0
    assert (a["sigma2"], a["t0"], a["perturbation"]) == (PerturbationConfig().sigma2, 10, "white")
    for node in (a, c):
        assert tuple(node["link_lengths"]) == ArmConfig().link_lengths and node["joint_scale"] == math.pi / 4
    assert v["mode"] == m["mode"] == "predict"  # learning: mode learn on both


def test_a_value_is_checked_once_for_every_user():
    @dataclass(frozen=True)
    class C:
        x: float = parameter(1.0, "x", lo=0.0, hi=2.0, open_low=True)
        n: int = parameter(3, "n", lo=1, hi=5)
        k: str = parameter("a", "k", choices=("a", "b"))
        v: tuple[float, ...] = parameter((1.0, 2.0), "v", length=2)

    x, n, k, v = specs(C)
    assert check_value(x, 2) == 2.0 and isinstance(check_value(x, 2), float)
    for bad, why in ((0.0, "x: must be > 0.0"), (2.5, "x: 2.5 is outside (0.0, 2.0]"), (math.nan, "finite"),
                     (math.inf, "finite"), ("1", "wrong type"), (True, "wrong type")):
        with pytest.raises(ValueError, match=re.escape(why)):
            check_value(x, bad)
    with pytest.raises(ValueError, match=r"n: 6 is outside \[1, 5\]"):
        check_value(n, 6)
    with pytest.raises(ValueError, match="k: must be one of a, b, got 'c'"):
        check_value(k, "c")
    with pytest.raises(ValueError, match="v: needs 2 values, got 1"):
        check_value(v, [1.0])
    with pytest.raises(TypeError, match="needs lo and hi"):
        parameter(1.0, "no range")

    @dataclass(frozen=True)
    class D:
        y: float = like(C, "x", dynamic=True, suffix=" (here)")

    y = spec_of(D, "y")
    assert (y.default, y.range.lo, y.range.hi, y.dynamic, y.description) == (1.0, 0.0, 2.0, True, "x (here)")


def test_the_training_options_are_the_training_configs():
    from pcaif_apps.cli import visual_recipe
    from pcaif_model.training_config import ALPHABET_VISUAL

    parser = build_parser()
    tv = parser.parse_args(["train-visual", "--out", "v.npz"])
    assert visual_recipe(tv) == VisualTrainingConfig()  # a, b, c: the notebook's recipe
    tv = parser.parse_args(["train-visual", "--out", "v.npz", "--letters", "all", "--seed", "3"])
    assert visual_recipe(tv) == replace(ALPHABET_VISUAL, seed=3)  # the alphabet's, the options over it
    tm = parser.parse_args(["train-motor", "--visual", "v.npz", "--out", "m.npz", "--hidden", "20"])
    assert {k: getattr(tm, k) for k in MOTOR_OPTIONS} == {**asdict(MotorTrainingConfig()), "n_hidden": 20}
    with pytest.raises(SystemExit):
        parser.parse_args(["train-visual", "--out", "v.npz", "--lr-out", "-1"])


def test_graph_run_steps_help_names_the_nodes_default():
    from pcaif_graph.cli import add_arguments

    g = argparse.ArgumentParser()
    add_arguments(g)
    run = g._subparsers._group_actions[0].choices["run"]
    steps = next(a for a in run._actions if a.dest == "steps")
    assert f"default {spec_of(NODE_PARAMETERS['arm_sim'], 'steps').default})" in steps.help


@pytest.mark.parametrize("args,message", [
    (["--set", "aif_controller.alpah_m=0.1"], "'alpah_m' is no parameter of aif_controller (did you mean alpha_m?)"),
    (["--set", "aif_control.alpha_m=0.1"], "'aif_control' is no node of the graph (did you mean aif_controller?)"),
    (["--set", "arm_sim.sigma2=500"], "--set arm_sim.sigma2=500: arm_sim.sigma2: 500.0 is outside [0.0, 100.0]"),
    (["--set", "arm_sim.sigma2=-1"], "arm_sim.sigma2: -1.0 is outside [0.0, 100.0]"),
    (["--set", "arm_sim.steps=1.5"], "arm_sim.steps: wrong type (expected an integer, got 1.5)"),
    (["--set", "aif_controller.weighting=both"], "aif_controller.weighting: must be one of fixed, precision"),
    (["--set", "motor_pcrnn.learn=true"], "motor_pcrnn.learn is renamed: learning is spelled mode:=learn"),
    (["--clock", "realtime", "--step-period", "0.0125"],
     "step_period 0.0125 s is no whole number of control periods (control_rate 200 Hz: 0.005 s)"),
    (["--clock", "realtime", "--step-period", "0.001"], "take step_period 0.005 s (k/control_rate) or control_rate 1000 Hz"),
])
def test_graph_run_refuses_a_bad_set_before_anything_starts(args, message, capsys, tmp_path):
    t0 = time.monotonic()
    outputs = ["--log-dir", str(tmp_path / "logs"), "--bag", str(tmp_path / "bag"), "--metrics", str(tmp_path / "m.json")]
    assert main(["graph", "run", "--letters", "a", *args, "--quiet", *outputs]) == 2
    err = capsys.readouterr().err
    assert message in err, err
    assert time.monotonic() - t0 < 5
    assert_nothing_left(tmp_path / "logs", tmp_path / "bag", tmp_path / "m.json")


@pytest.mark.parametrize("text,message", [
    ("aif_controller:\n  ros__parameters:\n    alpah_m: 0.1\n",
     "section 'aif_controller': 'alpah_m' is no parameter of aif_controller (did you mean alpha_m?)"),
    ("/**:\n  ros__parameters:\n    timeuot: 3.0\n", "'timeuot' is no parameter of any node of the graph (did you "
     "mean timeout?)"),
    ("/**/arm_sin:\n  ros__parameters:\n    sigma2: 0.1\n", "section '/**/arm_sin' is for no node of the graph (did "
     "you mean arm_sim?)"),
    ("arm_sim:\n  ros__parameters:\n    sigma2: .nan\n", "arm_sim.sigma2: must be a finite number"),
])
def test_graph_run_refuses_a_bad_params_file_before_anything_starts(text, message, tmp_path, capsys):
    f = tmp_path / "p.yaml"
    f.write_text(text)
    outputs = ["--log-dir", str(tmp_path / "logs"), "--bag", str(tmp_path / "bag"), "--metrics", str(tmp_path / "m.json")]
    assert main(["graph", "run", "--letters", "a", "--params", str(f), "--quiet", *outputs]) == 2
    err = capsys.readouterr().err
    assert message in err, err
    assert_nothing_left(tmp_path / "logs", tmp_path / "bag", tmp_path / "m.json")


def test_a_params_file_value_for_all_nodes_reaches_those_that_declare_it(tmp_path):
    from pcaif_graph.node_parameters import node_specs
    from pcaif_graph.params_file import merge_user_params

    f = tmp_path / "p.yaml"
    f.write_text("/**:\n  ros__parameters:\n    timeout: 3.0\n    sigma2: 0.2\n    use_sim_time: false\n")
    per = merge_user_params(str(f), {n: (*node_specs(n), "use_sim_time") for n in NODES})
    assert per["arm_sim"] == {"timeout": 3.0, "sigma2": 0.2, "use_sim_time": False}
    assert per["motor_pcrnn"] == {"timeout": 3.0, "use_sim_time": False}
    assert check_parameter("arm_sim", "timeout", 3, "x") == 3.0
