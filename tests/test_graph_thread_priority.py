"""The real-time graph on a busy machine, its nodes under SCHED_FIFO (``thread_priority``, the
default 50 of ros2_control's controller_manager): while two processes spin on the two cores, the
shipped 20-letter models write b, c, e through the MuJoCo arm at 10 ms and kp 100 with the correction
through the body's dynamics (10 gradient steps a step at α_m 10, docs/figures/realtime/
dynamics_gains_fifo.json), and keep their deadlines: the four nodes say they run SCHED_FIFO 50, at
most MISSED of the steps are missed, and the writing is near the kinematic writing. What the OS
refuses is a warning and the node runs on: the arm is asked for a CPU this machine does not have.

Measured here with the spinners (scripts/bench_realtime.py --busy runs the 20 letters, 3 steps a step):
at a load of 6-12 from the other engineers' work the default scheduler missed 30-41 % of 1200 steps
(0.822-1.165 from the kinematic writing), SCHED_FIFO 50 0-2 (0.167-0.171); at a load of 2-4, 4 % and
none (0.235, 0.159)."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from pcaif_apps.experiments.dynamics import QUICK_BABBLING
from pcaif_model.arm import Arm
from pcaif_model.dynamics_file import learn_body_dynamics, save_dynamics
from pcaif_model.models import load_model
from pcaif_model.mujoco_body import MujocoBodyConfig
from pcaif_model.paths import default_model

from bag_support import realtime_run

pytestmark = [pytest.mark.graph, pytest.mark.slow]

LETTERS = "b,c,e"
NODES = ("arm_sim", "aif_controller", "visual_pcrnn", "motor_pcrnn")
MISSED = 0.05  # of the steps; measured here with the spinners: 0 of 180 (the default scheduler, 20 letters: 4-41 %)
WRITING = 0.3  # from the kinematic writing; measured here: 0.140 (20 letters: 0.124-0.206; open loop 0.95)


def _fifo_allowed() -> bool:
    return subprocess.run(["chrt", "-f", "10", "true"], capture_output=True).returncode == 0


def test_under_load_the_fifo_graph_keeps_its_deadlines_and_writes_near_the_kinematic_arm(tmp_path):
    motor = load_model(default_model("motor", LETTERS.split(",")), kind="motor")
    dyn = save_dynamics(tmp_path / "dyn.npz", learn_body_dynamics(Arm(motor.arm), MujocoBodyConfig(kp=100.0), 0.01,
                                                                 0.003, QUICK_BABBLING))
    no_cpu = max(os.sched_getaffinity(0)) + 64
    fifo = _fifo_allowed()  # where the OS refuses FIFO, the load would only slow the rest of the suite
    spinners = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2 if fifo else 0)]
    try:
        m = realtime_run(tmp_path, "fifo", LETTERS, [
            "--thread-priority", "50", "--set", "arm_sim.control_rate=100", "--set", f"arm_sim.cpu_affinity='{no_cpu}'",  # a string (YAML: quoted)
            "--set", "aif_controller.forward_model=dynamics", "--set", f"aif_controller.forward_model_file={dyn}",
            "--set", "aif_controller.alpha_m=10", "--set", "aif_controller.iterations=10",
            "--set", "motor_pcrnn.alpha_h=0"])
    finally:
        for sp in spinners:
            sp.kill()
            sp.wait()
    logs = {n: (tmp_path / "logs_fifo" / f"{n}.log").read_text() for n in NODES}
    # what the OS refuses is named, and the node runs on (the run completed: realtime_run checks it)
    assert f"cpu_affinity {no_cpu} refused by the OS" in logs["arm_sim"]
    if not fifo:
        assert all("thread_priority 50 (SCHED_FIFO) refused by the OS" in t for t in logs.values()), logs
        pytest.skip("this OS refuses SCHED_FIFO to this user: the nodes warned and ran at the default priority")
    assert all("real-time scheduling: SCHED_FIFO 50" in t for t in logs.values()), logs
    steps = m["steps"]
    missed = m["deadline_misses"]["arm_sim"]
    print(f"FIFO 50 with both cores busy: {missed} of {steps} steps missed, latency p50 {m['latency_ms']['p50']:.2f} ms, "
          f"writing {m['writing_error']:.3f}, pens recognised {m['pen_recognition_accuracy']:.2f}")
    assert missed <= MISSED * steps, m["per_episode_timing"]
    assert m["writing_error"] < WRITING, m["pen_recognition"]
