#!/usr/bin/env python3
"""Benchmark of the live view's arm drawing: the CPU time the bridge spends per ``joint_states``
message on the arm (ArmScene.update, the SceneUpdate and FrameTransforms built and encoded by the
Foxglove SDK), against the baseline of decoding nothing but the forward kinematics
(Arm.joint_points of one posture), in the same run, over episodes of several lengths (the
SceneUpdate carries the episode's whole trace, so its cost grows with the step).

    .venv/bin/python scripts/bench_arm_scene.py [--steps 60 800] [--repeats 3]

Prints, per episode length, the median over repeats of the mean CPU µs per joint state, the
ratio to the baseline, and the size of the last step's two messages.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import numpy as np

from pcaif_model.arm import Arm, ArmConfig
from pcaif_viz.arm_scene import ArmScene, frame_transforms, scene_update

NAMES = ("shoulder", "elbow", "wrist")


def per_state_us(arm: Arm, theta: np.ndarray, draw: bool) -> tuple[float, int]:
    scene = ArmScene(arm, NAMES)
    scene.begin(0)
    size = 0
    t0 = time.process_time()
    for t, th in enumerate(theta):
        if draw:
            posture = scene.update(NAMES, th.tolist(), t)
            size = len(scene_update(posture, "canvas").encode()) + len(frame_transforms(posture, arm, NAMES, "canvas").encode())
        else:
            arm.joint_points(th[None])
    return 1e6 * (time.process_time() - t0) / len(theta), size


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=int, nargs="+", default=[60, 800])
    p.add_argument("--repeats", type=int, default=3)
    args = p.parse_args(argv)
    arm = Arm(ArmConfig())
    rng = np.random.default_rng(0)
    for steps in args.steps:
        theta = arm.joint_angles(rng.normal(size=(steps, arm.n_joints)))
        drawn, base, size = [], [], 0
        for _ in range(args.repeats):  # alternating, so the machine's load of the moment hits both
            us, size = per_state_us(arm, theta, True)
            drawn.append(us)
            base.append(per_state_us(arm, theta, False)[0])
        d, b = statistics.median(drawn), statistics.median(base)
        print(f"{steps:5d}-step episode: {d:7.1f} µs per joint state drawn, forward kinematics alone {b:5.1f} µs "
              f"(× {d / b:.0f}); last step's scene + transforms {size} bytes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
