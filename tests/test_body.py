"""The body interface: the joint map, the kinematic body (today's arm, to the last bit) and the
plant driving a body in lockstep."""

import numpy as np
import pytest

from pcaif_model.arm import Arm, ArmConfig
from pcaif_model.body import KinematicBody
from pcaif_model.episode import ArmSimulator
from pcaif_model.joint_map import JointMap

pytestmark = pytest.mark.unit


def test_joint_map_round_trips_and_bounds_the_ranges():
    jm = Arm().joint_map
    m = np.random.default_rng(0).normal(size=(50, 3)) * 2
    theta = jm.to_theta(m)
    np.testing.assert_allclose(jm.to_m(theta), m, rtol=1e-9, atol=1e-9)
    assert np.all(theta > jm.lower) and np.all(theta < jm.upper)
    np.testing.assert_allclose(jm.upper - jm.lower, 2 * np.pi / 4)
    assert np.all(np.isfinite(jm.to_m(jm.upper[None, :] + 1.0)))
    h = 1e-6
    np.testing.assert_allclose(jm.dtheta_dm(m), (jm.to_theta(m + h) - jm.to_theta(m - h)) / (2 * h), rtol=1e-6)


def test_joint_map_clamps_and_counts():
    jm = JointMap((0.0, 1.0), 0.5)
    out, n = jm.clamp(np.array([[0.6, 1.0], [-0.7, 1.4]]))
    assert n == 2
    np.testing.assert_array_equal(out, [[0.5, 1.0], [-0.5, 1.4]])


@pytest.mark.parametrize("kwargs, message", [({"offsets": (), "scale": 1.0}, "at least one joint"),
                                             ({"offsets": (0.0,), "scale": 0.0}, "joint_scale"),
                                             ({"offsets": (np.nan,), "scale": 1.0}, "non-finite")])
def test_bad_joint_maps_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        JointMap(**kwargs)


def test_kinematic_body_executes_the_set_point_at_once():
    arm = Arm()
    body = KinematicBody(arm)
    rest = body.reset(2)
    np.testing.assert_allclose(rest.pen, 0.0, atol=1e-12)
    assert body.joint_names == ("shoulder", "elbow", "wrist")
    m = np.random.default_rng(1).normal(size=(2, 3))
    theta = body.joint_map.to_theta(m)
    body.command(theta)
    state = body.advance(0.02)
    np.testing.assert_array_equal(state.position, theta)
    np.testing.assert_array_equal(state.pen, arm.forward(m))
    np.testing.assert_allclose(state.velocity, (theta - np.asarray(arm.config.joint_offsets)) / 0.02)
    assert state.time == pytest.approx(0.02)
    body.command(theta + 10.0)
    assert body.clamped == 6
    np.testing.assert_allclose(body.advance(0.02).position, body.joint_map.upper[None].repeat(2, 0))
    with pytest.raises(ValueError, match="shape"):
        body.command(theta[:1])
    with pytest.raises(ValueError, match="non-finite"):
        body.command(np.full((2, 3), np.nan))
    with pytest.raises(ValueError, match="dt"):
        body.advance(0.0)


@pytest.mark.parametrize("links", [(6.0, 4.0, 2.0), (3.0, 1.0, 1.0, 0.5)])
def test_plant_with_the_kinematic_body_gives_todays_numbers_exactly(links):
    arm = Arm(ArmConfig(link_lengths=links, joint_offsets=tuple(np.linspace(0, 1, len(links)))))
    plant = ArmSimulator(arm)
    plant.begin([0, 1, 2], 5)
    for u in np.random.default_rng(2).normal(size=(5, 3, len(links))):
        joints, pen = plant.execute(u)
        np.testing.assert_array_equal(joints, arm.joint_angles(u))
        np.testing.assert_array_equal(pen, arm.forward(u))


def test_replacing_the_plants_arm_replaces_its_kinematic_body():
    plant = ArmSimulator(Arm())
    longer = Arm(ArmConfig(link_lengths=(7.0, 4.0, 2.0)))
    plant.arm = longer
    u = np.zeros((1, 3))
    np.testing.assert_array_equal(plant.execute(u)[1], longer.forward(u))


def test_plant_refuses_a_body_of_another_number_of_joints():
    with pytest.raises(ValueError, match="2 joints for an arm of 3"):
        ArmSimulator(Arm(), body=KinematicBody(Arm(ArmConfig(link_lengths=(1.0, 1.0), joint_offsets=(0.0, 0.0)))))
