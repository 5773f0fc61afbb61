"""The capacity experiment at quick size (`pcaif experiment capacity --quick`): ours against the
MTRNN and RNN+FM baselines, each trained here, on 3 letters."""

import numpy as np
import pytest
from experiment_util import figures_exist, result


@pytest.mark.slow
def test_capacity_ours_competitive_with_the_bptt_baseline(ctx):
    """Ours (local rules, visual supervision only) against RNN+FM (BPTT through the same forward
    model): within 2× its test error at every letter count. The paper's claim: ours is competitive
    with MTRNN (n = 50), by the definition written into the result (mean ratio ≤ 1.25, ≤ 2× at every
    letter count). The MTRNN baselines do learn to draw: below 1.8 at every letter count (the pen
    left at the start is 2.2 from the letters a, b, c; the former MTRNN implementation was at 3.8–8)."""
    res = result(ctx, "capacity")
    figures_exist(ctx, res)
    n = res["numbers"]
    assert n["complete"]
    for model in ("ours_n50", "mtrnn_n50", "mtrnn_n100", "rnn_fm_n50"):
        assert all(np.isfinite(n["summary"][model]["mean"])), model
    ours = np.asarray(n["summary"]["ours_n50"]["mean"])
    fm = np.asarray(n["summary"]["rnn_fm_n50"]["mean"])
    assert np.all(ours <= 2.0 * fm), (ours, fm)
    assert np.all(ours < 1.5), ours  # ours writes the letters (the test letters' own spread is ≈ 0.43)
    for model in ("mtrnn_n50", "mtrnn_n100"):
        mt = np.asarray(n["summary"][model]["mean"])
        assert np.all(mt < 1.8), (model, mt)
    comp = n["competitiveness"]
    assert comp["competitive"], comp
    assert comp["mean_ratio"] <= 1.25 and comp["max_ratio"] <= 2.0, comp
