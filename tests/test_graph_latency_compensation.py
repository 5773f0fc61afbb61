"""The correction through the body's dynamics in real time as docs/graph.md#latency-compensation
recommends (``pcaif graph run --clock realtime --step-period 0.01``, the MuJoCo arm at kp 100): the
shipped 20-letter models write a few letters open loop (α_m = 0), with today's correction (a
dynamics file babbled with commands 3 ms late, one gradient step a step, α_m 30) and with the
latency-compensated one (a file of ``pcaif babble-body --latency-aware``: a model for every latency
from the joints' effort, the controller's ``latency_compensation``; three gradient steps a step at
α_m 10, chosen on the training letters with late commands and 2 % of the steps missed,
docs/figures/realtime/dynamics_gains_latency.json; the arm's ``control_rate`` at the step rate, so
that the controller takes one joint state a step), in the same test. On the letters whose episodes kept their deadlines (at most 10 % of the steps missed in
the three runs), the compensated writing is nearer the commands' kinematic writing than open loop
by a margin, and not behind today's correction; when no letter kept them (the machine's load), the
three runs are made again, up to ATTEMPTS times, then the test says so and skips."""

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
TODAY = ["--set", "aif_controller.alpha_m=30.0", "--set", "aif_controller.iterations=1"]  # tests/test_graph_dynamics_realtime.py
COMPENSATED = ["--set", "aif_controller.alpha_m=10.0", "--set", "aif_controller.iterations=3",
               "--set", "aif_controller.latency_compensation=true", "--set", "arm_sim.control_rate=100"]
ATTEMPTS = 2
MARGIN = 0.7  # compensated ≤ 0.7 × open loop; measured here (b, c, e) under SCHED_FIFO 50 (the nodes' default
# thread_priority): 0.162, today's 0.170, open loop 0.924, none missed; the default scheduler: 0.243, 0.344, 0.959


def _extra(extra: list[str]) -> list[str]:
    return ["--set", "motor_pcrnn.alpha_h=0.0", *extra]


def test_the_compensated_correction_writes_well_below_open_loop_and_not_behind_todays(tmp_path):
    motor = load_model(default_model("motor", LETTERS.split(",")), kind="motor")  # the shipped 20-letter model
    arm, body = Arm(motor.arm), MujocoBodyConfig(kp=100.0)
    today = save_dynamics(tmp_path / "today.npz", learn_body_dynamics(arm, body, 0.01, 0.003, QUICK_BABBLING))
    aware = save_dynamics(tmp_path / "aware.npz", learn_body_dynamics(arm, body, 0.01, 0.003, QUICK_BABBLING,
                                                                      latency_aware=True))
    dynamics = ["--set", "aif_controller.forward_model=dynamics"]
    runs, on_time, summary = realtime_runs_on_time(tmp_path, LETTERS, {
        "open loop": _extra(["--set", "aif_controller.alpha_m=0"]),
        "today": _extra([*dynamics, "--set", f"aif_controller.forward_model_file={today}", *TODAY]),
        "compensated": _extra([*dynamics, "--set", f"aif_controller.forward_model_file={aware}", *COMPENSATED])},
        ATTEMPTS)

    def error(m: dict) -> float:
        return writing_error_on(m, on_time)

    errors = {n: round(error(m), 3) for n, m in runs.items()}
    print(f"on time: letters {[LETTERS.split(',')[i] for i in on_time]}: {errors}")
    assert errors["open loop"] > 0.5, summary  # the body lags its commands: a case for the correction
    assert errors["compensated"] < MARGIN * errors["open loop"], (on_time, errors, summary)
    # and not behind today's: the graph's gain over it is 0.03-0.1 (0.243 against 0.344 here, 0.284-0.314 against
    # 0.345-0.580 on 20 letters) while a single run's misses move either by about as much; the in-process gain, free of
    # the load, is checked exactly in tests/test_latency_dynamics.py (0.367 against 0.451)
    assert errors["compensated"] < errors["today"] + 0.05, (on_time, errors, summary)
