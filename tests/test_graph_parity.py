"""The key test: the four-process graph and the in-process EpisodeRunner, same models, parameters
and seeds, agree at every step on every signal to 1e-9; every thread of each node's process runs
on the CPU the runner gave it (the lockstep's default, ``pcaif_graph/cpu_placement.py``)."""

from __future__ import annotations

import os

import numpy as np
import pytest

from graph_util import graph_signal, make_models, reference, running_graph, thread_cpus

pytestmark = pytest.mark.graph

TRACE_OF_TOPIC = {"o_v": "o_v", "eps_v": "eps_v", "c_v": "c_v", "m": "m", "p": "p", "m_star": "m_star",
                  "eps_m": "eps_m", "c_m": "c_m", "o_m": "o_m", "goal": "goal", "error": "error",
                  "error_sq": "error_sq", "active": "active", "joints": "joints", "pen": "pen",
                  "precision": "precision", "trust": "trust"}

CASES = {
    # visual model free-running (predict, α_h = 0), control on, no learning, no perturbation
    "predict": dict(visual={"mode": "predict", "alpha_h": 0.0}, motor={"alpha_h": 1e-4},
                    controller={"alpha_m": 1 / 24}, arm={"steps": 30}, letters="abc"),
    # both pathways: visual→motor (α_m > 0, intermittent threshold, scaling + rotation) and
    # motor→visual (visual α_h > 0, causes inferred), with the perturbation on
    "both_pathways": dict(visual={"mode": "infer", "inference": "gradient", "alpha_h": 0.05, "alpha_c": 0.5},
                          motor={"alpha_h": 0.01},
                          controller={"alpha_m": 0.03, "threshold": 5.0, "scale": 0.8, "rotation": 0.3},
                          arm={"steps": 30, "sigma2": 0.4, "t0": 5, "seed": 7}, letters="abc"),
    # the other reading of the paper's perturbation: one draw held for every t > t₀ (fig. 8b)
    "offset_perturbation": dict(visual={"mode": "predict", "alpha_h": 0.0}, motor={"alpha_h": 1e-4},
                                controller={"alpha_m": 1 / 24},
                                arm={"steps": 30, "sigma2": 0.6, "t0": 8, "seed": 4, "perturbation": "offset"},
                                letters="abc"),
    # precision weighting: both pathways on, each scaled by the trust of the controller's learned
    # precisions, which start from their prior at every episode (letters repeat: the same numbers)
    "precision_weighted": dict(visual={"mode": "predict", "alpha_h": 0.3}, motor={"alpha_h": 0.01},
                               controller={"alpha_m": 1 / 60, "weighting": "precision", "precision_tau": 5.0,
                                           "precision_prior_variance": 0.05, "precision_prior_weight": 2.0},
                               arm={"steps": 30, "sigma2": 0.4, "t0": 10, "seed": 5}, letters="abca"),
    # recognition (pcaif graph run --recognize): the motor network writes freely, the visual node's
    # letter hypotheses infer which letter it sees from what the arm writes
    "recognition": dict(visual={"mode": "infer"}, motor={"alpha_h": 1e-4}, controller={"alpha_m": 0.0},
                        arm={"steps": 30}, letters="abc"),
    # online motor learning over several episodes (letters repeat), visual learning per episode too
    "online_learning": dict(visual={"mode": "learn", "alpha_h": 0.01, "schedule": "episode", "lr_out": 0.05,
                                    "lr_rec": 1.0},
                            motor={"alpha_h": 1e-3, "mode": "learn", "schedule": "online", "lr_out": 0.3,
                                   "lr_rec": 30.0},
                            controller={"alpha_m": 1 / 24}, arm={"steps": 30, "sigma2": 0.2, "t0": 10, "seed": 3},
                            letters="abcab"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_graph_matches_episode_runner(case, tmp_path):
    cfg = CASES[case]
    vp, mp = make_models(tmp_path, n_hidden=40, seed=11)
    slack = {"timeout": 10.0}  # a loaded machine must not turn into a parity failure
    params = {"visual_pcrnn": {"model": str(vp), **cfg["visual"], **slack},
              "motor_pcrnn": {"model": str(mp), **cfg["motor"], **slack},
              "aif_controller": {**cfg["controller"], "timeout": 8.0}, "arm_sim": {**cfg["arm"], **slack}}
    letters, steps = list(cfg["letters"]), cfg["arm"]["steps"]
    with running_graph(params, tmp_path) as (procs, client):
        results = [client.run_episode(letter, i, procs, timeout=60) for i, letter in enumerate(letters)]
        pinned = {n: set(thread_cpus(p.pid).values()) for n, p in procs.procs.items()}
    if len(os.sched_getaffinity(0)) > 1:  # the lockstep's default: every thread of a node on its one CPU
        assert all(procs.cpu_affinity[n] for n in pinned), procs.cpu_affinity
        assert pinned == {n: {procs.cpu_affinity[n]} for n in pinned}, pinned
    for r in results:
        assert r.ok, r.reason
        assert r.steps == steps and r.lost == 0
    ref = reference(params, letters, steps)
    worst = 0.0
    for i, (r, want) in enumerate(zip(results, ref)):
        for key, name in TRACE_OF_TOPIC.items():
            got = graph_signal(r, key)
            exp = want[name].astype(np.float64)
            assert got.shape == exp.shape, (case, i, key, got.shape, exp.shape)
            diff = float(np.max(np.abs(got - exp))) if got.size else 0.0
            worst = max(worst, diff)
            assert diff <= 1e-9, f"{case}: episode {i} '{letters[i]}', signal {key}: max |graph − core| = {diff:.3e}"
    # the two pathways really were exercised
    if case == "both_pathways":
        assert any(np.ptp(graph_signal(r, "c_v"), axis=0).max() > 1e-6 for r in results)  # causes moved
        act = np.concatenate([graph_signal(r, "active") for r in results])
        assert 0 < act.sum() < act.size  # intermittent control both fired and held back
    if case == "precision_weighted":
        # every episode starts from the prior (equal trust) and the trust moves within it
        trust = [graph_signal(r, "trust") for r in results]
        assert all(np.array_equal(t[0], [0.5, 0.5]) and np.ptp(t[:, 0]) > 0.1 for t in trust)
    if case == "online_learning":
        # learning changed the motor model: the repeated letters are not written the same way
        assert np.max(np.abs(graph_signal(results[0], "m") - graph_signal(results[3], "m"))) > 1e-6
    print(f"{case}: max |graph − in-process| over all signals and steps = {worst:.3e}")
