"""Active inference through a body with dynamics: the quick `pcaif experiment dynamics` (the
shipped 20-letter models writing through the MuJoCo arm at a 10 ms step, kp 100) recomputed and
its claims checked on the numbers it writes."""

import json

import pytest

from pcaif_apps.experiments import REGISTRY, Context, run_experiment
from pcaif_apps.experiments.dynamics import GOAL_KINEMATIC, GOAL_RECOGNITION

pytestmark = pytest.mark.slow  # 15 s alone, 30 s beside other work: it writes through the physics 60 times


@pytest.fixture(scope="module")
def res(tmp_path_factory):
    ctx = Context(out=tmp_path_factory.mktemp("dynamics"), quick=True, log=lambda s: None)
    run_experiment("dynamics", ctx)
    out = json.loads((ctx.out / "dynamics.json").read_text())
    out["_dir"] = ctx.out
    return out


def test_the_correction_through_the_dynamics_writes_what_the_kinematic_arm_writes(res):
    s = res["numbers"]["cells"]["10 ms, kp 100"]["scores"]
    assert s["kinematic"]["kinematic"] == 0.0
    assert s["open_loop"]["kinematic"] >= 0.5  # the servo lags: the body matters here
    assert s["dynamics"]["kinematic"] <= GOAL_KINEMATIC
    # against the best simple alternatives, by the number
    assert s["dynamics"]["kinematic"] < 0.5 * s["early"]["kinematic"]
    assert s["dynamics"]["kinematic"] < 0.5 * s["measured"]["kinematic"]
    assert s["dynamics"]["test"] < s["open_loop"]["test"]
    assert s["dynamics"]["recognition"] >= GOAL_RECOGNITION
    assert all(res["numbers"]["claims"].values()), res["numbers"]["claims"]


def test_the_dynamics_model_is_learned_by_babbling_on_the_body_and_gains_are_recorded(res):
    cell = res["numbers"]["cells"]["10 ms, kp 100"]
    bab = cell["babbling"]
    assert bab["held_out_pen_error"] < 0.1 * bab["held_out_pen_step"]  # predicts far better than "no motion"
    for name in ("early", "measured", "dynamics"):
        assert cell["choices"][name]["grid"], name
        assert "train" in cell["choices"][name]["grid"][0]
    assert res["figures"] == ["fig_dynamics.png"] and (res["_dir"] / "fig_dynamics.png").stat().st_size > 10_000
    assert "dynamics" in REGISTRY


def test_in_real_time_the_correction_through_the_dynamics_still_writes_within_the_goal(res):
    """Commands 3 ms into their step (the graph's latency in real time at 10 ms): the open loop
    lags more than in lockstep, the correction through the dynamics learned on that body does not."""
    cell = res["numbers"]["cells"]["10 ms, kp 100"]
    rt, lockstep = cell["realtime"]["3 ms"], cell["scores"]
    assert rt["latency"] == 0.003 and rt["chosen"]
    assert rt["open_loop"]["kinematic"] > lockstep["open_loop"]["kinematic"]  # the latency costs open loop
    assert rt["dynamics"]["kinematic"] <= GOAL_KINEMATIC < rt["open_loop"]["kinematic"]
    assert rt["dynamics"]["recognition"] >= GOAL_RECOGNITION
