"""The sweeps of the experiments (pcaif_apps.experiments.sweep): the numbers of ``--jobs 2`` and of
a Dask cluster are the serial ones, bit for bit; a killed worker stops the sweep with a message
naming the runs it held and leaves no complete-looking result; an unreachable scheduler fails
within its timeout. Quick sizes with the shipped models (the perturbation experiment: the 35-point
control-gain grid and 18 perturbation runs)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pcaif_apps.experiments import Context, run_experiment
from pcaif_apps.experiments.cache import CACHE
from pcaif_apps.experiments.sweep import Run, SweepError, SweepSpec, run_sweep

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "models"
PCAIF = Path(sys.executable).with_name("pcaif")
TIMING = {"wall_seconds", "command", "git", "seconds", "training_seconds_total"}
MODEL_ARGS = ["--visual", str(MODELS / "visual_abc.npz"), "--motor", str(MODELS / "motor_abc.npz")]


def numbers(path: Path):
    """The result without what depends on the clock or the command line."""
    def strip(v):
        if isinstance(v, dict):
            return {k: strip(x) for k, x in v.items() if k not in TIMING}
        if isinstance(v, list):
            return [strip(x) for x in v]
        return v

    return strip(json.loads(path.read_text()))


def run_in_process(out: Path, spec: SweepSpec, data_path: Path) -> Path:
    CACHE.clear()  # the gains are cached per pair of models: recompute them through this sweep
    try:
        ctx = Context(out=out, quick=True, visual=str(MODELS / "visual_abc.npz"), motor=str(MODELS / "motor_abc.npz"),
                      data=str(data_path), log=lambda s: None, sweep=spec)
        run_experiment("perturbation", ctx)
    finally:
        CACHE.clear()
    return out / "perturbation.json"


@pytest.fixture(scope="module")
def serial(tmp_path_factory, data_path) -> Path:
    return run_in_process(tmp_path_factory.mktemp("serial"), SweepSpec(), data_path)


def cli(args: list[str], **kw) -> subprocess.CompletedProcess:
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}  # as the serial run in this process (scripts/test.sh)
    return subprocess.run([str(PCAIF), *args], capture_output=True, text=True, env=env, timeout=300, **kw)


@pytest.mark.slow
def test_two_local_processes_give_the_serial_numbers(serial, tmp_path, data_path):
    proc = cli(["experiment", "perturbation", "--quick", *MODEL_ARGS, "--data", str(data_path), "--jobs", "2",
                "--out", str(tmp_path)])
    assert proc.returncode == 0, proc.stderr
    got, want = numbers(tmp_path / "perturbation.json"), numbers(serial)
    assert got["numbers"]["gain_grid"] == want["numbers"]["gain_grid"]  # 35 runs of the gain sweep
    assert got == want  # every number, bit for bit (JSON floats round-trip exactly)


@pytest.mark.slow
def test_a_dask_cluster_gives_the_serial_numbers(serial, tmp_path, data_path):
    distributed = pytest.importorskip("distributed")  # installed by scripts/setup.sh (requirements.txt)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cluster:
        got = run_in_process(tmp_path, SweepSpec(dask=cluster.scheduler_address), data_path)
        ran = set(cluster.scheduler.task_prefixes)  # the functions of the tasks the scheduler was given
    assert {"control_gain_error", "evaluate"} <= ran  # the gain grid and the perturbation runs went there
    assert numbers(got) == numbers(serial)


def test_an_unreachable_scheduler_fails_within_its_timeout(tmp_path, data_path):
    t0 = time.monotonic()
    proc = cli(["experiment", "perturbation", "--quick", *MODEL_ARGS, "--data", str(data_path),
                "--dask", "tcp://127.0.0.1:9", "--dask-timeout", "2", "--out", str(tmp_path)])
    assert proc.returncode == 2
    assert "cannot reach the Dask scheduler at tcp://127.0.0.1:9 within 2 s" in proc.stderr
    assert time.monotonic() - t0 < 30
    assert not (tmp_path / "perturbation.json").exists()


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


def test_a_killed_worker_stops_the_sweep_cleanly(tmp_path, data_path):
    # the sweep's workers mark each run they start in a pcaif-sweep-* folder of the temporary directory
    # (its file, named for the run, holds the worker's pid): the victim is a worker into its first run
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "TMPDIR": str(tmp)}
    out = tmp_path / "out"
    proc = subprocess.Popen([str(PCAIF), "experiment", "capacity", "--quick", "--letter-counts", "1", "--jobs", "2",
                             "--data", str(data_path), "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        victim = None
        deadline = time.monotonic() + 120
        while victim is None and time.monotonic() < deadline and proc.poll() is None:
            for mark in tmp.glob("pcaif-sweep-*/*"):
                text = mark.read_text()
                if text.isdigit() and "spawn_main" in _cmdline(int(text)):
                    victim = int(text)
            time.sleep(0.1)
        assert victim is not None, "no worker process of the sweep was seen starting a run"
        os.kill(victim, signal.SIGKILL)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 2, err
    assert "a worker process died" in err and "runs held by the workers when it died" in err
    assert "p=1 seed=0" in err and f"pid {victim}" in err
    result = out / "capacity.json"
    if result.exists():  # the models finished before the kill, marked as a partial run
        assert json.loads(result.read_text())["numbers"]["complete"] is False
    assert not list(out.glob("*.tmp"))
    assert not list(tmp.glob("pcaif-sweep-*")), "the sweep left its run marks behind"


def _fails(x: float) -> float:
    raise ValueError(f"bad value {x}")


def test_a_failing_run_raises_its_own_error_naming_the_run():
    import math

    runs = [Run("first", math.sqrt, (4.0,)), Run("second", _fails, (1.0,))]
    with pytest.raises(ValueError, match="bad value 1.0") as info:
        run_sweep(SweepSpec(), runs, progress=False)
    assert any("in sweep run second" in n for n in getattr(info.value, "__notes__", []))
    assert run_sweep(SweepSpec(), runs[:1], progress=False) == [2.0]
    with pytest.raises(ValueError, match="jobs must be an integer"):
        SweepSpec(jobs=-1)
    with pytest.raises(ValueError, match="--dask ADDRESS"):
        SweepSpec(jobs=2, dask="tcp://x:1")
    assert SweepSpec(jobs=0).workers == len(os.sched_getaffinity(0))
    assert issubclass(SweepError, RuntimeError)
