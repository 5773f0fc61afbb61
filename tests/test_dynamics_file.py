"""The body's learned dynamics as a file (pcaif_model.dynamics_file, ``pcaif babble-body``): what is
saved is what is loaded and predicts the same, a bad file is refused naming it and the problem,
and ros2_control's joint_states are read by the file's joint names in any order."""

from __future__ import annotations

import numpy as np
import pytest
from sensor_msgs.msg import JointState

from pcaif_apps.cli import main
from pcaif_model.arm import Arm
from pcaif_model.babbling import BabblingConfig
from pcaif_model.body_dynamics import DynamicsConfig
from pcaif_model.dynamics_file import (
    DynamicsFileError,
    learn_body_dynamics,
    load_dynamics,
    save_dynamics,
)
from pcaif_model.mujoco_body import MujocoBodyConfig
from pcaif_ros.convert import Rejected, joint_states_in

pytestmark = pytest.mark.unit
QUICK = DynamicsConfig(babbling=BabblingConfig(steps=300, batch=2, seed=0))


def test_a_saved_dynamics_file_loads_and_predicts_the_same(tmp_path):
    learned = learn_body_dynamics(Arm(), MujocoBodyConfig(kp=100.0), 0.01, 0.003, QUICK)
    back = load_dynamics(save_dynamics(tmp_path / "d.npz", learned))
    assert back.arm == learned.arm and back.joint_names == ("shoulder", "elbow", "wrist")
    assert back.body["latency"] == 0.003 and back.body["kp"] == 100.0 and back.dynamics.step_period == 0.01
    x, c = np.random.default_rng(0).standard_normal((5, 6)), np.random.default_rng(1).standard_normal((5, 3))
    np.testing.assert_array_equal(back.dynamics.predict(x, c), learned.dynamics.predict(x, c))
    assert learned.info["held_out_pen_error"] < 0.1 * learned.info["held_out_pen_step"]  # it predicts the body


def test_bad_dynamics_files_are_refused_naming_them(tmp_path):
    with pytest.raises(DynamicsFileError, match="not found"):
        load_dynamics(tmp_path / "absent.npz")
    other = tmp_path / "other.npz"
    np.savez(other, meta=np.array('{"magic": "something else"}'))
    with pytest.raises(DynamicsFileError, match=f"{other} is not a pcaif body dynamics file"):
        load_dynamics(other)


def test_babble_body_writes_a_file_the_controller_reads(tmp_path, capsys):
    out = tmp_path / "dyn.npz"
    assert main(["babble-body", "--out", str(out), "--steps", "200", "--batch", "2", "--latency", "0.002"]) == 0
    df = load_dynamics(out)
    assert df.body["latency"] == 0.002 and df.info["samples"] == 200
    assert "held-out θ error" in capsys.readouterr().out


def test_joint_states_are_read_by_name_in_any_order():
    msg = JointState(name=["wrist", "extra", "shoulder", "elbow"], position=[3.0, 9.0, 1.0, 2.0],
                     velocity=[-3.0, 9.0, -1.0, -2.0], effort=[])
    pos, vel = joint_states_in(msg, ("shoulder", "elbow", "wrist"))
    np.testing.assert_array_equal(pos, [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(vel, [-1.0, -2.0, -3.0])
    with pytest.raises(Rejected, match="without \\['wrist'\\]"):
        joint_states_in(JointState(name=["shoulder", "elbow"], position=[0.0, 0.0], velocity=[0.0, 0.0]),
                        ("shoulder", "elbow", "wrist"))
    with pytest.raises(Rejected, match="0 velocity values for 3 joints"):
        joint_states_in(JointState(name=["shoulder", "elbow", "wrist"], position=[0.0] * 3),
                        ("shoulder", "elbow", "wrist"))
    with pytest.raises(Rejected, match="non-finite"):
        joint_states_in(JointState(name=["shoulder", "elbow", "wrist"], position=[0.0, float("nan"), 0.0],
                                   velocity=[0.0] * 3), ("shoulder", "elbow", "wrist"))
