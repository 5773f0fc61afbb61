"""The arm scene of the live view (pcaif_viz.arm_scene) without ROS: joint states in any name order
give the arm's forward kinematics, the trace restarts with the episode, and a joint state it cannot
draw is refused naming what is wrong."""

from __future__ import annotations

import numpy as np
import pytest
from foxglove.messages import SceneUpdate

from pcaif_model.arm import Arm, ArmConfig
from pcaif_viz.arm_scene import ArmScene, scene_update

from foxglove_client import protobuf_class

pytestmark = pytest.mark.unit
NAMES = ("shoulder", "elbow", "wrist")


def test_joint_states_by_name_drawn_by_forward_kinematics_with_the_episodes_trace():
    arm = Arm(ArmConfig())
    scene = ArmScene(arm, NAMES)
    rng = np.random.default_rng(0)
    ms = rng.normal(size=(6, 3))
    thetas = arm.joint_angles(ms)
    scene.begin(100)
    for t, theta in enumerate(thetas[:3]):
        posture = scene.update(["wrist", "shoulder", "elbow"], [theta[2], theta[0], theta[1]], 100 + t)
    np.testing.assert_allclose(posture.points, arm.link_points(ms[2:3])[0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(posture.pen, arm.forward(ms[2:3])[0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(posture.trace, arm.forward(ms[:3]), rtol=0, atol=1e-12)
    scene.begin(200)  # the next episode: its trace starts empty
    posture = scene.update([], thetas[3], 200)
    np.testing.assert_allclose(posture.trace, arm.forward(ms[3:4]), rtol=0, atol=1e-12)
    # the SDK's encoding, decoded with its own schema: the points drawn are the posture's
    update = scene_update(posture, "canvas")
    schema = SceneUpdate.get_schema()
    decoded = protobuf_class(schema.name, schema.data).FromString(update.encode())
    arm_entity = {e.id: e for e in decoded.entities}["arm"]
    links = np.array([[p.x, p.y] for p in arm_entity.lines[0].points])
    np.testing.assert_array_equal(links, posture.points)
    assert arm_entity.frame_id == "canvas" and (arm_entity.timestamp.seconds, arm_entity.timestamp.nanos) == (0, 200)


@pytest.mark.parametrize(("names", "positions", "needle"), [
    (["shoulder", "elbow"], [0.0, 0.0], "need ['shoulder', 'elbow', 'wrist']"),
    (["shoulder", "elbow", "wrist"], [0.0, 0.0], "with 2 positions"),
    ([], [0.0, 0.0], "2 positions and no names"),
    (["shoulder", "elbow", "wrist"], [0.0, float("nan"), 0.0], "not finite"),
])
def test_a_joint_state_it_cannot_draw_is_refused_naming_the_problem(names, positions, needle):
    scene = ArmScene(Arm(ArmConfig()), NAMES)
    with pytest.raises(ValueError) as exc:
        scene.update(names, positions, 0)
    assert needle in str(exc.value)


def test_the_trace_keeps_the_latest_pens_and_restarts_where_stamps_go_back(monkeypatch):
    import pcaif_viz.arm_scene as arm_scene

    monkeypatch.setattr(arm_scene, "MAX_TRACE", 4)
    arm = Arm(ArmConfig())
    scene = ArmScene(arm, NAMES)
    thetas = arm.joint_angles(np.random.default_rng(1).normal(size=(7, 3)))
    pens = arm.pen(thetas)
    for t in range(6):
        posture = scene.update([], thetas[t], 10 + t)
    np.testing.assert_array_equal(posture.trace, pens[2:6])  # the latest 4
    posture = scene.update([], thetas[6], 13)  # stamps went back to step 3: the trace before it, then this pen
    np.testing.assert_array_equal(posture.trace, np.vstack([pens[2:3], pens[6:7]]))
    scene.begin(20)
    posture = scene.update([], thetas[0], 19)  # late, of the episode before: drawn, not traced
    np.testing.assert_array_equal(posture.pen, pens[0])
    assert posture.trace.shape == (0, 2)
