"""Helpers of the graph tests: isolated ROS domains, small random-weight models, a graph with a
listener on every per-step topic, and the in-process reference run of the same episodes."""

from __future__ import annotations

import os
import time
from contextlib import contextmanager
from dataclasses import asdict
from pathlib import Path

import numpy as np

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"  # never talk to graphs of other hosts

from aif_controller_node.parameters import AIFControllerParameters
from arm_sim_node.parameters import ArmSimParameters
from motor_pcrnn_node.parameters import MotorPCRNNParameters
from pcaif_model.arm import Arm, ArmConfig
from pcaif_model.body_dynamics import DynamicsForwardModel
from pcaif_model.controller import (
    ActiveInferenceController,
    ControllerConfig,
)
from pcaif_model.dynamics_file import load_dynamics
from pcaif_model.episode import (
    ArmSimulator,
    EpisodeRunner,
    PCRNNUnit,
    PerturbationConfig,
)
from pcaif_model.learning import LearningRates, LocalLearner
from pcaif_model.models import (
    ModelFile,
    calibration_of,
    load_model,
    save_model,
)
from pcaif_model.mujoco_body import MujocoBody, MujocoBodyConfig
from pcaif_model.pcrnn import PCRNN
from pcaif_model.pcrnn_parameters import PCRNNConfig
from pcaif_model.precision import PrecisionConfig, Weighting
from pcaif_model.recognition import HypothesisUnit
from pcaif_ros import topics
from pcaif_ros.lifetime import PARENT_ENV
from visual_pcrnn_node.parameters import VisualPCRNNParameters

from ros_domains import (
    domain_id,
)


def child_pids(pid: int) -> list[int]:
    """The processes whose parent is ``pid`` (from /proc)."""
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.parent.name))
    return out


def run_processes(log_dir: Path | None = None, runner: int | None = None) -> list[int]:
    """The processes running now that a ``pcaif graph run`` started: those whose command line or
    environment names its ``--log-dir`` (the nodes read ``log_dir/params.yaml``, the recorder
    ``log_dir/recorder_params.yaml``, and every one gets the DDS profile in ``log_dir``), or whose
    environment names ``runner`` as the process they end with (``pcaif_ros.lifetime``). Found
    from /proc, so orphans of a runner that exited or was killed are found too."""
    where = os.fsencode(log_dir) if log_dir is not None else None
    parent = f"{PARENT_ENV}={runner}".encode() if runner is not None else None

    def ours(item: bytes) -> bool:
        return item == parent or (where is not None and (item == where or where + b"/" in item))

    out = []
    for proc in Path("/proc").glob("[0-9]*"):
        pid = int(proc.name)
        if pid == os.getpid() or not running(pid):
            continue
        try:
            seen = (proc / "cmdline").read_bytes().split(b"\0") + (proc / "environ").read_bytes().split(b"\0")
        except OSError:  # gone meanwhile, or not ours
            continue
        if any(ours(item) for item in seen if item):
            out.append(pid)
    return out


def assert_nothing_left(log_dir: Path | None = None, *outputs: Path, runner: int | None = None,
                        started: bool = False) -> None:
    """What a refused or killed ``pcaif graph run`` must leave: no process of the run still running
    (:func:`run_processes`), none of ``outputs`` (its bag directory, its metrics file) written or
    half-written, and, unless it ``started`` its nodes, no node log in ``log_dir`` (nothing was
    started)."""
    deadline = time.monotonic() + 20  # a process of a killed runner sees its parent gone and ends by itself
    while (left := run_processes(log_dir, runner)) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not left, f"processes of the run are left running: {left}"
    written = [str(p) for p in outputs if p.exists() or p.is_symlink()]
    assert not written, f"the run left {written}"
    if log_dir is not None and not started:
        logs = sorted(p.name for p in log_dir.glob("*.log"))
        assert not logs, f"the refused run started processes: {logs}"


def running(pid: int) -> bool:
    """The process exists and has not exited (a zombie nobody reaped counts as exited)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def thread_cpus(pid: int) -> dict[int, str]:
    """Each thread's allowed CPUs (``Cpus_allowed_list`` of /proc/PID/task/TID/status, e.g. "1" or "0-1")."""
    out = {}
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            status = (task / "status").read_text()
        except OSError:
            continue  # the thread ended meanwhile
        out[int(task.name)] = next(line.split(":", 1)[1].strip() for line in status.splitlines()
                                   if line.startswith("Cpus_allowed_list:"))
    return out


def make_models(tmp: Path, n_hidden: int = 40, seed: int = 0, letters=("a", "b", "c")) -> tuple[Path, Path]:
    """Random-weight visual and motor models (parity does not need trained weights)."""
    v = PCRNN.random(PCRNNConfig(n_hidden=n_hidden, n_causes=len(letters), n_out=2), seed)
    m = PCRNN.random(PCRNNConfig(n_hidden=n_hidden, n_causes=len(letters), n_out=3), seed + 1)
    vp, mp = tmp / "visual.npz", tmp / "motor.npz"
    save_model(vp, ModelFile(model=v, kind="visual", letters=tuple(letters)))
    save_model(mp, ModelFile(model=m, kind="motor", letters=tuple(letters), arm=ArmConfig()))
    return vp, mp


STEP_KEYS = [t.key for t in topics.step_topics() if t.trace or t.key == "visual_target"]


@contextmanager
def running_graph(params: dict, tmp: Path, listen=STEP_KEYS, prefer_install: bool = False, nodes=None):
    """The four nodes as processes plus a listening client; yields (procs, client)."""
    from pcaif_graph.client import GraphClient
    from pcaif_graph.processes import NODES, GraphProcesses

    dom = domain_id()
    procs = GraphProcesses(params, log_dir=tmp / "logs", prefer_install=prefer_install, domain_id=dom, nodes=nodes)
    procs.start()
    client = None
    try:
        client = GraphClient(listen=listen, domain_id=dom, run_id=procs.run_id)
        client.wait_for_graph(procs, 60.0, nodes=tuple(nodes or NODES))
        yield procs, client
    finally:
        if client is not None:
            client.close()
        procs.exit_codes = procs.stop()


def reference(params: dict, letters, steps: int) -> list[dict[str, np.ndarray]]:
    """The same episodes in-process with EpisodeRunner (batch 1, episode index i for letter i)."""
    vp = {**asdict(VisualPCRNNParameters()), **params["visual_pcrnn"]}  # the nodes' defaults, then the test's
    mp = {**asdict(MotorPCRNNParameters()), **params["motor_pcrnn"]}
    vmf, mmf = load_model(vp["model"], "visual"), load_model(mp["model"], "motor")
    mode = vp["mode"]
    v_learner = (LocalLearner(vmf.model, LearningRates.uniform(vp["lr_out"], vp["lr_rec"]), vp["schedule"])
                 if mode == "learn" else None)
    m_learner = (LocalLearner(mmf.model, LearningRates.uniform(mp["lr_out"], mp["lr_rec"]), mp["schedule"])
                 if mp["mode"] == "learn" else None)
    if mode == "infer" and vp["inference"] == "hypotheses":
        visual = HypothesisUnit(vmf.model, calibration_of(vmf))
    else:
        visual = PCRNNUnit(vmf.model, vp["alpha_h"], vp["alpha_c"], mode == "infer", v_learner)
    motor = PCRNNUnit(mmf.model, mp["alpha_h"], 0.0, False, m_learner)
    c = {**asdict(AIFControllerParameters()), **params["aif_controller"]}
    arm = Arm(mmf.arm or ArmConfig())
    ctrl = ActiveInferenceController(arm, ControllerConfig(
        alpha_m=c["alpha_m"], threshold=c["threshold"], iterations=c["iterations"], scale=c["scale"],
        rotation=c["rotation"], weighting=Weighting(c["weighting"]),
        precision=PrecisionConfig(tau=c["precision_tau"], prior_variance=c["precision_prior_variance"],
                                  prior_weight=c["precision_prior_weight"])))
    dynamics = None
    if c["forward_model"] == "dynamics":  # the controller's forward model through the body's learned dynamics
        dynamics = DynamicsForwardModel(arm, load_dynamics(c["forward_model_file"]).dynamics)
        ctrl = ActiveInferenceController(dynamics, ctrl.config)
    a = {**asdict(ArmSimParameters()), **params["arm_sim"]}
    body = (MujocoBody(arm, MujocoBodyConfig(kp=a["kp"], kv=a["kv"], timestep=a["physics_step"], mjcf=a["mjcf"]))
            if a["body"] == "mujoco" else None)
    plant = ArmSimulator(arm, PerturbationConfig(a["sigma2"], a["t0"], a["seed"], a["perturbation"]), body=body,
                         step_period=a["step_period"])
    runner = EpisodeRunner(visual, motor, ctrl, plant, dynamics=dynamics)
    out = []
    for i, letter in enumerate(letters):
        cv = vmf.model.uniform_causes(1) if mode == "infer" else vmf.model.one_hot([vmf.label(letter)])
        cm = mmf.model.one_hot([mmf.label(letter)])
        tr = runner.run(cv, cm, steps=steps, episodes=[i])
        out.append({k: v[0] for k, v in tr.signals.items()})
    return out


def graph_signal(result, key: str) -> np.ndarray:
    """A per-step signal the client collected, shaped like the trace: (T,) for scalars, else (T, k)."""
    arr = result.signals[key]
    if key in ("error_sq", "active"):
        return arr[:, 0]
    return arr


BODY_SIGNALS = ("o_v", "m", "p", "m_star", "o_m", "goal", "error", "error_sq", "joints", "pen", "c_m", "eps_m")


def assert_graph_equals_core(results, ref, steps: int, signals=BODY_SIGNALS, tol: float = 1e-9,
                             what: str = "") -> float:
    """Every episode ran whole with nothing lost, and each signal the graph gave equals the core's to
    ``tol``; the largest difference."""
    worst = 0.0
    for i, (r, want) in enumerate(zip(results, ref, strict=True)):
        assert r.ok and r.steps == steps and r.lost == 0, r.reason
        for key in signals:
            got, exp = graph_signal(r, key), want[key].astype(np.float64)
            assert got.shape == exp.shape, (key, got.shape, exp.shape)
            diff = float(np.max(np.abs(got - exp)))
            worst = max(worst, diff)
            assert diff <= tol, f"{what}episode {i}, {key}: max |graph − core| = {diff:.3e}"
    return worst
