"""The MuJoCo body against the kinematic arm, its MJCF models and its refusals."""

import numpy as np
import pytest

from pcaif_model.arm import Arm, ArmConfig
from pcaif_model.body import KinematicBody
from pcaif_model.episode import ArmSimulator
from pcaif_model.mujoco_body import (
    MjcfError,
    MujocoBody,
    MujocoBodyConfig,
    arm_mjcf,
    default_kv,
    mjcf_links,
)

pytestmark = pytest.mark.unit

STIFF = MujocoBodyConfig(kp=5000.0)  # critically damped for 0.1 kg·m²: settles well within 0.2 s


def _drive(body, arm, m, dt):
    body.reset(m.shape[0])
    out = []
    for t in range(m.shape[1]):
        body.command(arm.joint_map.to_theta(m[:, t]))
        out.append(body.advance(dt))
    return out


@pytest.mark.parametrize("links", [(6.0, 4.0, 2.0), (5.0, 3.0, 2.0, 1.0)])
def test_stiff_servos_with_a_long_step_write_what_the_kinematic_arm_writes(links):
    arm = Arm(ArmConfig(link_lengths=links, joint_offsets=(0.0, np.pi / 2) + (0.0,) * (len(links) - 2)))
    masses = (1.5, 1.0, 0.5, 0.25)[: len(links)]
    m = np.random.default_rng(0).normal(size=(4, 6, len(links)))
    mj = _drive(MujocoBody(arm, MujocoBodyConfig(kp=5000.0, link_masses=masses)), arm, m, 0.2)
    kin = _drive(KinematicBody(arm), arm, m, 0.2)
    for a, b in zip(mj, kin):
        np.testing.assert_allclose(a.pen, b.pen, atol=1e-3)
        np.testing.assert_allclose(a.position, b.position, atol=1e-3)
        assert abs(a.time - b.time) < 1e-12
    assert np.abs(mj[-1].velocity).max() < 1e-2


def test_soft_servos_lag_behind_the_set_point():
    """The dynamics the body exists for: kp 100 at a 10 ms step does not reach its set-point."""
    arm = Arm()
    m = np.full((1, 1, 3), 0.5)
    state = _drive(MujocoBody(arm), arm, m, 0.01)[0]
    gap = np.linalg.norm(state.pen - arm.forward(m[:, 0]))
    assert gap > 0.5
    assert np.all(state.velocity > 0) and np.all(state.effort > 0)  # accelerating towards the set-point


def test_rest_posture_puts_the_pen_at_the_letters_start():
    state = MujocoBody().reset(3)
    np.testing.assert_allclose(state.pen, 0.0, atol=1e-9)
    np.testing.assert_allclose(state.position, np.tile([0.0, np.pi / 2, 0.0], (3, 1)))


def test_set_points_are_clamped_and_counted():
    body = MujocoBody(config=STIFF)
    body.reset(1)
    body.command(np.array([[5.0, np.pi / 2, -5.0]]))
    assert body.clamped == 2
    state = body.advance(0.3)
    np.testing.assert_allclose(state.position[0], [np.pi / 4, np.pi / 2, -np.pi / 4], atol=1e-3)
    with pytest.raises(ValueError, match="non-finite"):
        body.command(np.array([[np.nan, 0.0, 0.0]]))
    with pytest.raises(ValueError, match="shape"):
        body.command(np.zeros((2, 3)))
    with pytest.raises(ValueError, match="whole number of physics steps"):
        body.advance(0.0105)


def test_a_users_mjcf_file_drives_like_the_generated_model(tmp_path):
    arm = Arm()
    path = tmp_path / "arm.xml"
    path.write_text(arm_mjcf(arm, MujocoBodyConfig()).replace('name="shoulder"', 'name="j1"'))
    body = MujocoBody(arm, MujocoBodyConfig(mjcf=str(path)))
    assert body.joint_names == ("j1", "elbow", "wrist")
    m = np.random.default_rng(1).normal(size=(2, 4, 3))
    for a, b in zip(_drive(body, arm, m, 0.01), _drive(MujocoBody(arm), arm, m, 0.01)):
        np.testing.assert_array_equal(a.pen, b.pen)


def test_a_users_mjcf_file_is_the_planar_arm_of_its_joints_and_pen(tmp_path):
    """mjcf_links (the live view draws the body of a file with it): the links and the first joint's
    place of the file, so that the arm of those links puts the pen where MuJoCo puts it."""
    arm = Arm(ArmConfig(link_lengths=(5.5, 3.5, 3.0), base=(-1.0, 0.5)))
    moved = arm_mjcf(arm, MujocoBodyConfig()).replace('<body name="link1" pos="0.0 0 0">',
                                                       '<body name="link1" pos="0.1 -0.05 0">')
    path = _file(tmp_path, moved)
    lengths, (x0, y0) = mjcf_links(path)
    np.testing.assert_allclose(lengths, (5.5, 3.5, 3.0), rtol=0, atol=1e-12)
    assert (x0, y0) == pytest.approx((2.0, -1.0), abs=1e-12)  # 0.1 m and -0.05 m at 0.05 m a unit
    drawn = Arm(ArmConfig(link_lengths=lengths, base=(arm.config.base[0] + x0, arm.config.base[1] + y0),
                          joint_offsets=(0.0,) * 3))
    body = MujocoBody(arm, MujocoBodyConfig(mjcf=path, kp=5000.0))
    for state in _drive(body, arm, np.random.default_rng(2).normal(size=(1, 5, 3)), 0.2):
        np.testing.assert_allclose(drawn.pen(state.position), state.pen, rtol=0, atol=1e-9)
    bent = moved.replace('<body name="link2" pos="0.275 0 0">', '<body name="link2" pos="0.275 0.02 0">')
    with pytest.raises(MjcfError, match="not a chain along \\+x") as info:
        mjcf_links(_file(tmp_path, bent))
    assert path in str(info.value)
    with pytest.raises(MjcfError, match="no site named 'pen'"):
        mjcf_links(_file(tmp_path, moved.replace('<site name="pen"', '<site name="tip"')))


def _file(tmp_path, text):
    path = tmp_path / "user.xml"
    path.write_text(text)
    return str(path)


def test_bad_mjcf_files_are_refused_naming_the_file_and_what_is_missing(tmp_path):
    good = arm_mjcf(Arm(), MujocoBodyConfig())
    cases = [
        ("<mujoco><worldbody><body></mujoco>", "does not parse"),
        (good.replace('<site name="pen"', '<site name="tip"'), "no site named 'pen'"),
        (good.replace('name="elbow" type="hinge"', 'name="elbow" type="slide"'), "has 2 hinge joints, the motor model 3"),
    ]
    for text, message in cases:
        path = _file(tmp_path, text)
        with pytest.raises(MjcfError, match=message) as info:
            MujocoBody(Arm(), MujocoBodyConfig(mjcf=path))
        assert path in str(info.value)
    path = _file(tmp_path, good)
    with pytest.raises(MjcfError, match="no hinge joint named knee") as info:
        MujocoBody(Arm(), MujocoBodyConfig(mjcf=path, joint_names=("shoulder", "knee", "wrist")))
    assert path in str(info.value)
    two_links = Arm(ArmConfig(link_lengths=(6.0, 4.0), joint_offsets=(0.0, 0.0)))
    with pytest.raises(MjcfError, match="has 3 hinge joints, the motor model 2"):
        MujocoBody(two_links, MujocoBodyConfig(mjcf=path))
    with pytest.raises(MjcfError, match="no such file"):
        MujocoBody(Arm(), MujocoBodyConfig(mjcf=str(tmp_path / "absent.xml")))


@pytest.mark.parametrize("kwargs, message", [({"kp": 0.0}, "kp must be > 0"), ({"kv": -1.0}, "kv must be ≥ 0"),
                                             ({"timestep": float("nan")}, "timestep"),
                                             ({"integrator": "leapfrog"}, "integrator"),
                                             ({"link_masses": (1.0, 0.0, 1.0)}, "link masses"),
                                             ({"joint_names": ("a", "a", "b")}, "distinct")])
def test_bad_configs_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        MujocoBodyConfig(**kwargs)


def test_default_damping_and_mass_count():
    assert MujocoBodyConfig(kp=100.0).damping == pytest.approx(2 * np.sqrt(10.0)) == default_kv(100.0)
    with pytest.raises(ValueError, match="2 link masses for an arm of 3 links"):
        MujocoBody(Arm(), MujocoBodyConfig(link_masses=(1.0, 1.0)))


def test_the_plant_steps_the_physics_one_step_period_per_step():
    arm = Arm()
    body = MujocoBody(arm, STIFF)
    plant = ArmSimulator(arm, body=body, step_period=0.2)
    plant.begin([0, 1], 3)
    m = np.random.default_rng(3).normal(size=(3, 2, 3))
    for t in range(3):
        joints, pen = plant.execute(m[t])
        np.testing.assert_allclose(pen, arm.forward(m[t]), atol=1e-3)
    assert plant.state is not None and plant.state.time == pytest.approx(0.6)
