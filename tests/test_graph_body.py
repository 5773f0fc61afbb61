"""A learned forward model and a change of body through the node graph: the controller learns f̂
online from arm/pen, the arm's link lengths change between episodes (refused during one, and
validated), and the episodes equal the in-process EpisodeRunner's, value for value."""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np
import pytest

from pcaif_model.arm import Arm, ArmConfig
from pcaif_model.babbling import BabblingConfig, babble
from pcaif_model.controller import ActiveInferenceController, ControllerConfig
from pcaif_model.episode import ArmSimulator, EpisodeRunner, PCRNNUnit
from pcaif_model.forward_model import (
    ForwardModelConfig,
    ForwardModelFile,
    LearnedForwardModel,
    load_forward_model,
    save_forward_model,
)
from pcaif_model.models import load_model

from graph_util import STEP_KEYS, graph_signal, make_models, running_graph

pytestmark = pytest.mark.graph
NEW_LINKS = (7.0, 3.0, 2.0)


def _forward_file(tmp_path):
    fm = LearnedForwardModel(ForwardModelConfig(n_hidden=16, seed=4))
    babble(fm, Arm(), BabblingConfig(steps=400, batch=16, eval_every=400))
    return save_forward_model(tmp_path / "forward.npz", ForwardModelFile(fm, ArmConfig()))


def _reference(vp, mp, fp, letters, steps, change_after, lr, alpha_m, alpha_h):
    vmf, mmf = load_model(vp, "visual"), load_model(mp, "motor")
    fm = load_forward_model(fp).model.copy(lr=lr)
    plant = ArmSimulator(Arm(ArmConfig()))
    runner = EpisodeRunner(PCRNNUnit(vmf.model), PCRNNUnit(mmf.model, alpha_h),
                           ActiveInferenceController(fm, ControllerConfig(alpha_m=alpha_m)), plant, forward_learner=fm)
    out = []
    for i, letter in enumerate(letters):
        if i == change_after:
            plant.arm = Arm(replace(ArmConfig(), link_lengths=NEW_LINKS))
        tr = runner.run(vmf.model.one_hot([vmf.label(letter)]), mmf.model.one_hot([mmf.label(letter)]), steps,
                        episodes=[i])
        out.append({k: v[0] for k, v in tr.signals.items()})
    return out


def test_learned_forward_model_and_change_of_body_match_the_core(tmp_path):
    from geometry_msgs.msg import PointStamped

    from pcaif_graph.processes import GraphError
    from pcaif_ros.qos import STEP_QOS

    vp, mp = make_models(tmp_path, n_hidden=30, seed=8)
    fp = _forward_file(tmp_path)
    lr, alpha_m, alpha_h, steps = 0.02, 1 / 24, 1e-3, 25
    slack = {"timeout": 10.0}
    params = {"visual_pcrnn": {"model": str(vp), **slack}, "motor_pcrnn": {"model": str(mp), "alpha_h": alpha_h, **slack},
              "aif_controller": {"alpha_m": alpha_m, "forward_model": "learned", "forward_model_file": str(fp),
                                 "forward_lr": lr, "timeout": 8.0},
              "arm_sim": {"steps": steps, **slack}}
    letters, change_after = ["a", "b", "c", "a"], 2
    results = []
    with running_graph(params, tmp_path, listen=STEP_KEYS) as (procs, client):
        bad_pen = client.node.create_publisher(PointStamped, "arm/pen", STEP_QOS)
        deadline = time.monotonic() + 10
        while bad_pen.get_subscription_count() < 2:  # the controller and the listener
            assert time.monotonic() < deadline, "injector not matched"
            client.spin_for(0.05)
        for i, letter in enumerate(letters):
            if i == change_after:
                refused = {(7.0, 3.0): "2 values for an arm of 3 joints", (7.0, -3.0, 2.0): "must be > 0",
                           (7.0, math.nan, 2.0): "must be finite"}
                for value, reason in refused.items():
                    with pytest.raises(GraphError, match="refused") as err:
                        client.set_parameters("arm_sim", {"link_lengths": list(value)})
                    assert reason in str(err.value), (value, str(err.value))
                with pytest.raises(GraphError, match="out of range"):
                    client.set_parameters("aif_controller", {"forward_lr": -1.0})
                with pytest.raises(GraphError, match="read-only"):
                    client.set_parameters("aif_controller", {"forward_model": "analytic"})
                with pytest.raises(GraphError, match="out of range"):
                    client.set_parameters("arm_sim", {"sensor_sigma": -1.0})
                client.set_parameters("arm_sim", {"link_lengths": list(NEW_LINKS)})
                nan_pen = PointStamped()
                nan_pen.point.x = math.nan
                bad_pen.publish(nan_pen)  # rejected and counted, never learned from
                lifted = PointStamped()
                lifted.point.z = 1.0
                bad_pen.publish(lifted)
                client.spin_for(0.3)
            r = client.run_episode(letter, i, procs, timeout=60)
            assert r.ok and r.steps == steps and r.lost == 0, r.reason
            results.append(r)
        client.spin_for(0.3)
    rejected = [e for e in client.events if e.get("event") == "rejected" and e.get("node") == "aif_controller"]
    assert len(rejected) == 2 and all(e["topic"].endswith("arm/pen") for e in rejected), rejected
    assert any("non-finite" in e["reason"] for e in rejected) and any("z = 1.0" in e["reason"] for e in rejected)
    ref = _reference(vp, mp, fp, letters, steps, change_after, lr, alpha_m, alpha_h)
    for i, (r, want) in enumerate(zip(results, ref)):
        for key in STEP_KEYS:
            if key not in want:
                continue
            got, exp = graph_signal(r, key), want[key].astype(np.float64)
            assert got.shape == exp.shape, (i, key)
            diff = float(np.max(np.abs(got - exp)))
            assert diff <= 1e-9, f"episode {i}, {key}: max |graph − core| = {diff:.3e}"
    # the controller's oᵐ is f̂, not the arm's f; after the change the pen is the new body's
    old, new = Arm(), Arm(replace(ArmConfig(), link_lengths=NEW_LINKS))
    r0 = results[0]
    assert not np.allclose(graph_signal(r0, "o_m"), old.forward(graph_signal(r0, "m") + graph_signal(r0, "p")))
    last = results[-1]
    np.testing.assert_allclose(graph_signal(last, "pen"), new.forward(graph_signal(last, "m_star")), atol=1e-12)
    np.testing.assert_allclose(graph_signal(r0, "pen"), old.forward(graph_signal(r0, "m_star")), atol=1e-12)


@pytest.mark.parametrize("compensate", [False, True], ids=["measured", "compensated"])
def test_measured_pen_control_matches_the_core(compensate, tmp_path):
    """arm/pen_measured (noise σ, delay k, stamped with the step it belongs to) and the
    controller's measured sensory error: the graph equals EpisodeRunner with its SensoryChannel;
    a NaN reading is rejected and counted."""
    from geometry_msgs.msg import PointStamped

    from pcaif_model.sensing import (
        SensingConfig,
        SensorConfig,
        SensoryChannel,
        SensorySource,
        sensor_noise,
    )
    from pcaif_ros.convert import stamp_ns
    from pcaif_ros.qos import STEP_QOS

    vp, mp = make_models(tmp_path, n_hidden=30, seed=9)
    sigma, k, steps, alpha_m = 0.05, 2, 20, 0.03
    slack = {"timeout": 10.0}
    params = {"visual_pcrnn": {"model": str(vp), **slack}, "motor_pcrnn": {"model": str(mp), "alpha_h": 1e-3, **slack},
              "aif_controller": {"alpha_m": alpha_m, "sensory_source": "measured", "delay_compensation": compensate,
                                 "sensor_delay": k, "timeout": 8.0},
              "arm_sim": {"steps": steps, "sensor_sigma": sigma, "sensor_delay": k, "sensor_seed": 4,
                          "link_lengths": list(NEW_LINKS), **slack}}
    letters = ["a", "c"]
    readings = []  # (stamp, x, y) of every arm/pen_measured (not per step: T − k per episode)
    with running_graph(params, tmp_path, listen=STEP_KEYS) as (procs, client):
        client.node.create_subscription(PointStamped, "arm/pen_measured", lambda msg: readings.append(
            (stamp_ns(msg.header.stamp), msg.point.x, msg.point.y)), STEP_QOS)
        bad = client.node.create_publisher(PointStamped, "arm/pen_measured", STEP_QOS)
        deadline = time.monotonic() + 10
        while bad.get_subscription_count() < 2:  # the controller and this test
            assert time.monotonic() < deadline, "injector not matched"
            client.spin_for(0.05)
        results = [client.run_episode(letters[0], 0, procs, timeout=60)]
        nan = PointStamped()
        nan.point.y = math.nan
        bad.publish(nan)
        client.spin_for(0.3)
        results.append(client.run_episode(letters[1], 1, procs, timeout=60))
        client.spin_for(0.3)
    for r in results:
        assert r.ok and r.steps == steps and r.lost == 0, r.reason
    rejected = [e for e in client.events if e.get("event") == "rejected"]
    assert len(rejected) == 1 and rejected[0]["topic"].endswith("arm/pen_measured"), rejected
    # in-process: the controller's f is the old body's, the plant the new one's
    vmf, mmf = load_model(vp, "visual"), load_model(mp, "motor")
    channel = SensoryChannel(Arm(), SensingConfig(SensorySource.MEASURED, compensate, k), SensorConfig(sigma, k, 4))
    runner = EpisodeRunner(PCRNNUnit(vmf.model), PCRNNUnit(mmf.model, 1e-3),
                           ActiveInferenceController(channel.forward_model, ControllerConfig(alpha_m=alpha_m)),
                           ArmSimulator(Arm(replace(ArmConfig(), link_lengths=NEW_LINKS))), sensing=channel)
    good = np.array(sorted(r for r in readings if np.isfinite(r[1:]).all()))
    assert good.shape == (len(letters) * (steps - k), 3)
    for i, (letter, r) in enumerate(zip(letters, results)):
        tr = runner.run(vmf.model.one_hot([vmf.label(letter)]), mmf.model.one_hot([mmf.label(letter)]), steps,
                        episodes=[i])
        for key in STEP_KEYS:
            if key in tr.signals:
                diff = float(np.max(np.abs(graph_signal(r, key) - tr[key][0])))
                assert diff <= 1e-9, f"episode {i}, {key}: max |graph − core| = {diff:.3e}"
        # the sensor's readings: T − k of them, the pen of steps 0 … T−k−1 plus its seeded noise
        got = good[i * (steps - k):(i + 1) * (steps - k), 1:]
        np.testing.assert_allclose(got, (tr["pen"][0] + sensor_noise(SensorConfig(sigma, k, 4), i, steps))[: steps - k],
                                   atol=1e-12)


def test_a_reading_that_does_not_come_is_reported_and_the_step_runs_on_the_forward_model(tmp_path):
    """The arm's sensor is 3 steps late, the controller expects 0: every step waits ``timeout`` for
    its reading, reports it on episode/status naming arm/pen_measured and sensor_delay, and runs
    on the forward model alone; the episode completes."""
    vp, mp = make_models(tmp_path, n_hidden=20, seed=2)
    params = {"visual_pcrnn": {"model": str(vp), "timeout": 10.0}, "motor_pcrnn": {"model": str(mp), "timeout": 10.0},
              "aif_controller": {"sensory_source": "measured", "sensor_delay": 0, "timeout": 0.3},
              "arm_sim": {"steps": 5, "sensor_delay": 3, "timeout": 10.0}}
    with running_graph(params, tmp_path, listen=("m", "p", "o_m")) as (procs, client):
        r = client.run_episode("a", 0, procs, timeout=60)
        client.spin_for(0.3)
    assert r.ok and r.steps == 5, r.reason
    errors = [e for e in client.events if e.get("event") == "error" and e.get("node") == "aif_controller"]
    assert len(errors) >= 3 and all("arm/pen_measured" in e["reason"] and "sensor_delay" in e["reason"]
                                    for e in errors), errors
    # every step ran on the forward model: oᵐ = f(m + p)
    np.testing.assert_allclose(graph_signal(r, "o_m"), Arm().forward(graph_signal(r, "m") + graph_signal(r, "p")),
                               atol=1e-12)
