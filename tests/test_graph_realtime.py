"""The graph in real time (``pcaif graph run --clock realtime``): the shipped 20-letter models write
every letter through the MuJoCo arm at 10 ms a step while the body runs on the wall clock; the
per-step latency and the deadline misses are in the metrics JSON and on /diagnostics, read by a
subscriber of this test, and both say the same; the visual node recognises the letters live, the
runner reads what the body wrote. A step period too short for the graph: steps are missed,
counted, and nothing stalls (every episode ends on the clock). In lockstep the runner's writing
metrics equal the in-process core's through the same MuJoCo arm."""

from __future__ import annotations

import json
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

from pcaif_apps.experiments.dynamics import LetterWriter
from pcaif_model.arm import Arm, ArmConfig
from pcaif_model.body import KinematicBody
from pcaif_model.data import ALPHABET
from pcaif_model.models import calibration_of, load_model
from pcaif_model.mujoco_body import MujocoBody, MujocoBodyConfig
from pcaif_model.paths import default_model
from pcaif_model.recognition import recognize
from pcaif_ros.process import RosProcess

from bag_support import PY, ROOT, ros_env
from graph_util import domain_id

pytestmark = [pytest.mark.graph, pytest.mark.slow]


class Diagnostics:
    """A subscriber of /diagnostics in this process (the ROS convention's topic, absolute)."""

    def __init__(self) -> None:
        self.domain = domain_id()  # one domain for this subscriber and the graph it listens to
        self.process = RosProcess(domain_id=self.domain, signals=False, watch_parent=False)
        self.node = self.process.node("realtime_test_diagnostics")
        self.statuses: list[tuple[str, int, dict[str, str], str]] = []
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on, 10000)

    def _on(self, msg: DiagnosticArray) -> None:
        for s in msg.status:
            level = s.level if isinstance(s.level, int) else int.from_bytes(s.level, "little")
            self.statuses.append((s.name, level, {kv.key: kv.value for kv in s.values}, s.message))

    def run(self, args: list[str], timeout: float) -> subprocess.CompletedProcess:
        """``pcaif graph run ARGS`` while this subscriber listens."""
        proc = subprocess.Popen([PY, "-m", "pcaif_apps.cli", "graph", "run", *args], env=ros_env(ROS_DOMAIN_ID=self.domain), cwd=ROOT,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        t0 = time.monotonic()
        assert self.process.executor is not None
        while proc.poll() is None and time.monotonic() - t0 < timeout:
            self.process.executor.spin_once(timeout_sec=0.05)
        if proc.poll() is None:
            proc.kill()
        out, err = proc.communicate(timeout=30)
        for _ in range(20):  # what is still on its way
            self.process.executor.spin_once(timeout_sec=0.05)
        return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)

    def of(self, node: str) -> list[tuple[str, int, dict[str, str], str]]:
        return [s for s in self.statuses if s[0] == f"{node}: step deadlines"]

    def close(self) -> None:
        self.process.close()


@pytest.fixture
def diagnostics():
    d = Diagnostics()
    yield d
    d.close()


def _metrics(path: Path) -> dict:
    return json.loads(path.read_text())


def test_the_twenty_letters_in_real_time_with_the_mujoco_arm(tmp_path, diagnostics):
    out = tmp_path / "m.json"
    r = diagnostics.run(["--letters", "all", "--recognize", "--clock", "realtime", "--step-period", "0.01",
                         "--set", "arm_sim.body=mujoco", "--metrics", str(out), "--python"], timeout=240)
    assert r.returncode == 0, r.stdout + r.stderr
    m = _metrics(out)
    steps = 60 * len(ALPHABET)
    assert m["clock"] == "realtime" and m["episodes_ok"] == len(ALPHABET) and m["steps"] == steps
    assert all(m["params"][n]["clock"] == "realtime" for n in ("arm_sim", "aif_controller", "visual_pcrnn", "motor_pcrnn"))
    assert m["params"]["arm_sim"]["step_period"] == 0.01
    # every step of the body is accounted: a command in its window (with its latency) or a miss
    arm = diagnostics.of("arm_sim")
    assert len(arm) == steps, len(arm)
    missed = sum(int(v["missed"]) for _, _, v, _ in arm)
    for e in range(len(ALPHABET)):  # each status's running count is the episode's misses up to its step
        ep = [v for _, _, v, _ in arm if v["episode"] == str(e)]
        assert [int(v["misses"]) for v in ep] == list(np.cumsum([int(v["missed"]) for v in ep])), e
    on_time = [float(v["latency_ms"]) for _, _, v, _ in arm if v["missed"] == "0"]
    assert missed == m["deadline_misses"]["arm_sim"] and len(on_time) + missed == steps
    # how many make their deadline depends on the machine's load (3 % missed at load 2, 60-80 % at load 5 here;
    # scripts/bench_realtime.py measures it): some do, and their latency is within the step
    assert on_time and m["steps_missed_fraction"] == missed / steps
    assert all(level == (DiagnosticStatus.WARN[0] if v["missed"] == "1" else DiagnosticStatus.OK[0])
               for _, level, v, _ in arm)
    # the latencies on /diagnostics are the JSON's (the arm's done reports, µs): the same numbers
    assert m["latency_ms"]["p50"] == pytest.approx(float(np.percentile(on_time, 50)), abs=0.002)
    assert m["latency_ms"]["max"] == pytest.approx(max(on_time), abs=0.002) and 0 < max(on_time) < 10.0
    # the networks' and the controller's misses: /diagnostics' end-of-episode reports are the JSON's
    for node in ("visual_pcrnn", "motor_pcrnn", "aif_controller"):
        ends = [int(v["misses"]) for _, _, v, msg in diagnostics.of(node) if "steps missed" in msg]
        assert len(ends) == len(ALPHABET) and sum(ends) == m["deadline_misses"][node], (node, ends)
    # recognition in real time: the visual node's, live, and what the body wrote read by the runner
    assert [p["letter"] for p in m["recognition"]] == list(ALPHABET)
    assert [p["letter"] for p in m["pen_recognition"]] == list(ALPHABET)
    assert m["recognition_accuracy"] >= 0.5, m["recognition"]  # 1.00 at load 2-5 here; chance is 0.05
    # the MuJoCo arm at 10 ms and kp 100 lags its commands (in-process lockstep: 0.93 from the kinematic writing)
    assert 0.5 < m["writing_error"] < 3.0
    print(f"real time, 20 letters, 10 ms: {missed} of {steps} steps missed, latency p50 {m['latency_ms']['p50']:.2f} "
          f"ms p99 {m['latency_ms']['p99']:.2f} ms; recognition (visual node) {m['recognition_accuracy']:.2f}, "
          f"of the pen {m['pen_recognition_accuracy']:.2f}; writing {m['writing_error']:.3f} from the kinematic")


def test_a_step_period_too_short_for_the_graph_is_missed_counted_and_never_stalls(tmp_path, diagnostics):
    out = tmp_path / "m.json"
    r = diagnostics.run(["--letters", "a,b", "--clock", "realtime", "--step-period", "0.001", "--steps", "40",
                         "--set", "arm_sim.body=mujoco", "--set", "arm_sim.control_rate=1000", "--metrics", str(out), "--python"],
                        timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    m = _metrics(out)
    assert m["episodes_ok"] == 2 and m["steps"] == 80
    # 1 ms is shorter than a step's round trip through four processes: steps are missed, and counted
    assert m["deadline_misses"]["arm_sim"] > 0 and m["late_commands"] >= 0
    warned = [s for s in diagnostics.of("arm_sim") if s[1] == DiagnosticStatus.WARN[0]]
    assert len(warned) == m["deadline_misses"]["arm_sim"] and len(diagnostics.of("arm_sim")) == 80
    # the episodes end on the clock: 40 ms of steps each (and the start's lead), nothing waits for a late step
    for ep in m["per_episode"]:
        assert ep["ok"] and ep["wall_s"] < 1.0, ep


def test_in_lockstep_the_runner_reads_what_the_core_writes_through_the_mujoco_arm(tmp_path, diagnostics):
    """The writing metrics against the in-process core (pcaif experiment dynamics' open loop at 10 ms,
    kp 100): the same distance to the kinematic writing and the same letters recognised from the pen."""
    out = tmp_path / "m.json"
    letters = "abcdeg"
    r = diagnostics.run(["--letters", ",".join(letters), "--recognize", "--step-period", "0.01", "--set",
                         "arm_sim.body=mujoco", "--metrics", str(out), "--python"], timeout=240)
    assert r.returncode == 0, r.stdout + r.stderr
    m = _metrics(out)
    assert m["clock"] == "lockstep" and m["deadline_misses"] == dict.fromkeys(m["deadline_misses"], 0)
    assert diagnostics.of("arm_sim") == []  # nothing on /diagnostics in lockstep
    visual, motor = load_model(default_model("visual", ALPHABET), kind="visual"), load_model(
        default_model("motor", ALPHABET), kind="motor")
    arm = Arm(motor.arm or ArmConfig())
    w = LetterWriter(visual, motor, arm, 0.01, labels=np.array([motor.letters.index(c) for c in letters]))
    pen, kinematic = w.run(MujocoBody(arm, MujocoBodyConfig(kp=100.0)))["pen"], w.run(KinematicBody(arm))["pen"]
    assert m["writing_error"] == pytest.approx(float(np.linalg.norm(pen - kinematic, axis=-1).mean()), abs=1e-9)
    seen = recognize(visual.model, pen, calibration_of(visual))[:, -1].argmax(-1)
    assert [p["recognized"] for p in m["pen_recognition"]] == [visual.letters[k] for k in seen]
