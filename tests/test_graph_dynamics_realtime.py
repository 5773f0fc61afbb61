"""The correction through the body's dynamics in real time (``pcaif graph run --clock realtime
--step-period 0.01``, the MuJoCo arm at kp 100): the shipped 20-letter models write a few letters
open loop (α_m = 0) and with the controller's ``forward_model:=dynamics`` (a dynamics file babbled
here with commands 3 ms late, the graph's p50 tick-to-command latency; one gradient step a step
with the α_m chosen for it on the training letters, α_m 30, and the motor network's α_h 0), each
step starting from the latest joint state. On the letters whose episodes kept their
deadlines (at most 10 % of the steps missed, in both runs), the corrected writing is nearer the
commands' kinematic writing by a margin measured on this machine (docs/graph.md); when none did
(the machine's load), the test says so and skips."""

from __future__ import annotations

import pytest

from pcaif_apps.experiments.dynamics import QUICK_BABBLING
from pcaif_model.arm import Arm
from pcaif_model.dynamics_file import learn_body_dynamics, save_dynamics
from pcaif_model.models import load_model
from pcaif_model.mujoco_body import MujocoBodyConfig
from pcaif_model.paths import default_model

from bag_support import realtime_runs_on_time, writing_error_on

pytestmark = [pytest.mark.graph, pytest.mark.slow]

LETTERS = "b,c,e"
# chosen on the training letters for one gradient step a step, 10 ms, kp 100, commands 3 ms late
# (scripts/realtime_gains.py, docs/figures/realtime/dynamics_gains.json); the motor network's α_h as the
# dynamics experiment chose it (docs/figures/dynamics.json)
ALPHA_M, ITERATIONS, ALPHA_H_M = 30.0, 1, 0.0
ATTEMPTS = 3
MARGIN = 0.7  # corrected ≤ 0.7 × open loop; measured here: 0.29–0.40 of open loop's 0.95–1.0 (docs/graph.md)


def _extra(extra: list[str]) -> list[str]:
    return ["--set", f"motor_pcrnn.alpha_h={ALPHA_H_M}", *extra]


def test_the_correction_through_the_dynamics_writes_nearer_the_kinematic_writing_in_real_time(tmp_path):
    motor = load_model(default_model("motor", LETTERS.split(",")), kind="motor")  # the shipped 20-letter model
    dyn = save_dynamics(tmp_path / "dynamics.npz", learn_body_dynamics(Arm(motor.arm), MujocoBodyConfig(kp=100.0),
                                                                        0.01, 0.003, QUICK_BABBLING))
    # the claim is the correction's on a graph that keeps its deadlines: the letters whose episodes missed at
    # most 10 % of their steps in both runs (a missed step holds the body's last command; under the load of
    # other work on the 2 cores the graph misses 40-85 % of them, and then corrects worse than open loop).
    # A load spike passes: the pair of runs is made again, up to ATTEMPTS times, until some letters kept them.
    runs, on_time, summary = realtime_runs_on_time(tmp_path, LETTERS, {
        "open loop": _extra(["--set", "aif_controller.alpha_m=0"]),
        "corrected": _extra(["--set", "aif_controller.forward_model=dynamics", "--set",
                             f"aif_controller.forward_model_file={dyn}", "--set", f"aif_controller.alpha_m={ALPHA_M}",
                             "--set", f"aif_controller.iterations={ITERATIONS}"])}, ATTEMPTS)
    open_loop, corrected = runs["open loop"], runs["corrected"]

    def error(m: dict) -> float:
        return writing_error_on(m, on_time)

    print(f"on time: letters {[LETTERS.split(',')[i] for i in on_time]}, corrected {error(corrected):.3f}, open loop "
          f"{error(open_loop):.3f}")
    assert error(open_loop) > 0.5, summary  # the body lags its commands: a case for the correction
    assert error(corrected) < MARGIN * error(open_loop), (on_time, error(corrected), error(open_loop), summary)
