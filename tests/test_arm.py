import numpy as np
import pytest

from pcaif_model.arm import Arm, ArmConfig
from pcaif_model.reach import reach_distance


def test_rest_posture_puts_the_pen_where_letters_start():
    arm = Arm()
    np.testing.assert_allclose(arm.forward(np.zeros((1, 3))), [[0.0, 0.0]], atol=1e-12)
    pts = arm.link_points(np.zeros((1, 3)))[0]
    np.testing.assert_allclose(pts, [[-6, -6], [0, -6], [0, -2], [0, 0]], atol=1e-12)


@pytest.mark.parametrize("links", [(6.0, 4.0, 2.0), (3.0, 1.0), (2.0, 2.0, 1.0, 0.5, 0.25)])
def test_jacobian_matches_finite_differences(links):
    cfg = ArmConfig(link_lengths=links, joint_offsets=tuple(np.linspace(0, 1, len(links))))
    arm = Arm(cfg)
    rng = np.random.default_rng(1)
    m = rng.normal(size=(7, len(links)))
    _, jac = arm.forward_and_jacobian(m)
    h = 1e-6
    for j in range(len(links)):
        dm = np.zeros_like(m)
        dm[:, j] = h
        fd = (arm.forward(m + dm) - arm.forward(m - dm)) / (2 * h)
        np.testing.assert_allclose(jac[:, :, j], fd, rtol=1e-6, atol=1e-8)


def test_forward_agrees_with_link_points():
    arm = Arm()
    m = np.random.default_rng(0).normal(size=(5, 3))
    np.testing.assert_allclose(arm.link_points(m)[:, -1], arm.forward(m), atol=1e-12)
    # links keep their lengths whatever the posture
    seg = np.linalg.norm(np.diff(arm.link_points(m), axis=1), axis=-1)
    np.testing.assert_allclose(seg, np.broadcast_to([6, 4, 2], seg.shape))
    # at measured joint angles θ (a body's joint_states): the same points, the pen that pen(θ) gives
    theta = arm.joint_angles(m)
    np.testing.assert_array_equal(arm.joint_points(theta), arm.link_points(m))
    np.testing.assert_allclose(arm.joint_points(theta)[:, -1], arm.pen(theta), atol=1e-12)
    with pytest.raises(ValueError, match="joint angles theta"):
        arm.joint_points(theta[:, :2])


def test_joint_range_is_bounded_by_the_tanh_squashing():
    arm = Arm()
    th = arm.joint_angles(np.array([[1e3, -1e3, 0.0]]))
    np.testing.assert_allclose(th, [[np.pi / 4, np.pi / 2 - np.pi / 4, 0.0]])


@pytest.mark.parametrize("links", [(6.0, 4.0, 2.0), (3.0, 1.0)])
def test_reach_distance_is_zero_inside_the_workspace_and_the_nearest_posture_outside(links):
    arm = Arm(ArmConfig(link_lengths=links, joint_offsets=tuple(np.linspace(0, 1, len(links)))))
    rng = np.random.default_rng(2)
    reachable = arm.forward(rng.normal(size=(50, len(links))))
    np.testing.assert_allclose(reach_distance(arm, reachable), 0.0, atol=1e-3)
    # points beyond the joint ranges: none of 200,000 random postures comes closer than the answer
    far = reachable * 1.6 + rng.normal(scale=2.0, size=reachable.shape)
    d = reach_distance(arm, far)
    postures = arm.forward(np.arctanh(rng.uniform(-1, 1, size=(200_000, len(links))) * (1 - 1e-12)))
    sampled = np.array([np.min(np.linalg.norm(postures - point, axis=-1)) for point in far])
    assert np.all(d <= sampled + 1e-9) and d.max() > 1.0
    with pytest.raises(ValueError, match="non-finite"):
        reach_distance(arm, np.array([[0.0, np.nan]]))
    with pytest.raises(ValueError, match="grid_points"):
        reach_distance(arm, reachable, grid_points=0)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"link_lengths": (6.0, -1.0, 2.0)}, "link lengths must be > 0"),
        ({"link_lengths": (6.0, 4.0)}, "joint offsets for 2 links"),
        ({"joint_scale": 0.0}, "joint_scale must be > 0"),
        ({"base": (0.0, float("nan"))}, "non-finite"),
    ],
)
def test_bad_arm_configs_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        ArmConfig(**kwargs)


def test_bad_commands_are_refused():
    arm = Arm()
    with pytest.raises(ValueError, match=r"shape \(2, 2\), expected \(any, 3\)"):
        arm.forward(np.zeros((2, 2)))
    with pytest.raises(ValueError, match="non-finite"):
        arm.forward(np.array([[0.0, np.nan, 0.0]]))
