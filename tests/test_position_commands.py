"""Position commands as ros2_control's forward_position_controller takes them: bad commands (wrong
length, NaN, infinite) are rejected and counted and the body holds its last command; set-points
outside the joint ranges are clamped and counted."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pcaif_model.arm import Arm
from pcaif_model.position_commands import PositionCommands

pytestmark = pytest.mark.unit


def test_bad_commands_are_rejected_counted_and_the_last_command_is_held():
    jm = Arm().joint_map
    pc = PositionCommands(jm)
    np.testing.assert_array_equal(pc.held, jm.offsets)  # the rest posture before any command
    good = jm.to_theta(np.array([0.2, -0.3, 0.1]))
    out = pc.offer(good)
    assert out.rejected is None and out.clamped == 0
    np.testing.assert_array_equal(out.theta, good)
    for bad, why in (([0.1, 0.2], "2 values for a body of 3 joints"), ([0.1, 0.2, 0.3, 0.4], "4 values"),
                     ([0.1, math.nan, 0.3], "non-finite"), ([math.inf, 0.2, 0.3], "non-finite")):
        out = pc.offer(bad)
        assert out.rejected is not None and why in out.rejected, (bad, out.rejected)
        np.testing.assert_array_equal(out.theta, good)  # held
    assert pc.rejected == 4 and pc.clamped == 0
    pc.reset()
    np.testing.assert_array_equal(pc.held, jm.offsets)
    assert pc.rejected == 4


def test_set_points_outside_the_joint_ranges_are_clamped_and_counted():
    jm = Arm().joint_map
    pc = PositionCommands(jm)
    wild = np.asarray(jm.upper) + np.array([0.5, -0.1, 2.0])  # joints 0 and 2 beyond the upper end
    out = pc.offer(wild)
    assert out.rejected is None and out.clamped == 2 and pc.clamped == 2
    np.testing.assert_array_equal(out.theta, [jm.upper[0], wild[1], jm.upper[2]])
    out = pc.offer(np.asarray(jm.lower) - 1.0)
    assert pc.clamped == 5
    np.testing.assert_array_equal(out.theta, jm.lower)
