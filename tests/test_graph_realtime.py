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
    # every step of the body is accounted in the JSON: a command in its window (with its latency) or a miss
    per = m["per_episode_timing"]
    assert [p["episode"] for p in per] == list(range(len(ALPHABET)))
    assert all(p["on_time"] + p["missed"]["arm_sim"] == 60 for p in per), per
    missed = m["deadline_misses"]["arm_sim"]
    assert sum(p["missed"]["arm_sim"] for p in per) == missed and m["steps_missed_fraction"] == missed / steps
    # how many make their deadline depends on the machine's load and on the OS granting the nodes SCHED_FIFO (their
    # thread_priority 50: 0 missed at load 4-13 here; the default scheduler: 3 % at load 2, 60-80 % at load 5;
    # scripts/bench_realtime.py measures it, tests/test_graph_thread_priority.py asserts it): some do, and their
    # latency is within the step
    assert sum(p["on_time"] for p in per) > 0 and all(p["latency_ms_max"] is None or 0 < p["latency_ms_max"] < 10.0
                                                      for p in per)
    # ... and on /diagnostics, a status per step. The subscriber of this test is discovered by the arm while the
    # first episodes run (the runner waits for the graph's own readers only): from its first status on, every
    # step of every episode is there, and says what the JSON says
    arm = diagnostics.of("arm_sim")
    first = int(arm[0][2]["episode"]) + 1 if arm and arm[0][2]["step"] != "0" else int(arm[0][2]["episode"])
    assert first <= 5, f"the test's subscriber matched only in episode {first}"
    for e in range(first, len(ALPHABET)):
        ep = [(level, v) for _, level, v, _ in arm if v["episode"] == str(e)]
        assert [int(v["step"]) for _, v in ep] == list(range(60)), e
        flags = [int(v["missed"]) for _, v in ep]
        assert [int(v["misses"]) for _, v in ep] == list(np.cumsum(flags)), e  # the running count, per step
        assert sum(flags) == per[e]["missed"]["arm_sim"] and int(ep[-1][1]["late_commands"]) == per[e]["late_commands"]
        assert all(level == (DiagnosticStatus.WARN[0] if f else DiagnosticStatus.OK[0]) for (level, _), f in
                   zip(ep, flags))
        lat = [float(v["latency_ms"]) for _, v in ep if v["missed"] == "0"]
        assert len(lat) == per[e]["on_time"]
        if lat:  # the µs of the arm's done report, in ms with three decimals on /diagnostics
            assert max(lat) == pytest.approx(per[e]["latency_ms_max"], abs=0.002)
    # the networks' and the controller's misses: /diagnostics' end-of-episode reports are the JSON's
    for node in ("visual_pcrnn", "motor_pcrnn", "aif_controller"):
        ends = {int(v["episode"]): int(v["misses"]) for _, _, v, msg in diagnostics.of(node) if "steps missed" in msg}
        assert all(ends[e] == per[e]["missed"][node] for e in range(first, len(ALPHABET))), (node, ends)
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
    r = diagnostics.run(["--letters", "a,b,c,d", "--clock", "realtime", "--step-period", "0.001", "--steps", "400",
                         "--set", "arm_sim.body=mujoco", "--set", "arm_sim.control_rate=1000", "--metrics", str(out), "--python"],
                        timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    m = _metrics(out)
    assert m["episodes_ok"] == 4 and m["steps"] == 1600
    # 1 ms is shorter than a step's round trip through four processes: steps are missed, and counted
    assert m["deadline_misses"]["arm_sim"] > 0
    # on /diagnostics (the last episode: this test's subscriber is discovered while the first ones run), a
    # status per step, WARN for each step missed
    last = m["per_episode_timing"][-1]
    got = [s for s in diagnostics.of("arm_sim") if s[2]["episode"] == str(last["episode"])]
    assert [int(s[2]["step"]) for s in got] == list(range(400))
    assert sum(s[1] == DiagnosticStatus.WARN[0] for s in got) == last["missed"]["arm_sim"] > 0
    # the episodes end on the clock: 0.4 s of steps each (and the start's lead), nothing waits for a late step
    for ep in m["per_episode"]:
        assert ep["ok"] and ep["wall_s"] < 1.5, ep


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
