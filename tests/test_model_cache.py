"""The quick models' cache shared by processes (pcaif_apps.experiments.model_cache): a pair is made
once for a key, by one of the processes that race for it, and read back exactly by the others; a
new key or a corrupt entry makes it again."""

import multiprocessing
import time

import numpy as np

from pcaif_apps.experiments.model_cache import ModelCache
from pcaif_model.arm import ArmConfig
from pcaif_model.models import ModelFile
from pcaif_model.pcrnn import PCRNN
from pcaif_model.pcrnn_parameters import PCRNNConfig

KEY = {"letters": ["a", "b"], "recipe": {"iterations": 3}}


def pair(seed=0):
    vis = ModelFile(model=PCRNN.random(PCRNNConfig(n_hidden=8, n_causes=2, n_out=2, tau=4.0), seed), kind="visual",
                    letters=("a", "b"))
    mot = ModelFile(model=PCRNN.random(PCRNNConfig(n_hidden=6, n_causes=2, n_out=3, tau=4.0), seed + 1), kind="motor",
                    letters=("a", "b"), arm=ArmConfig())
    return vis, mot, {"trained_here": True, "seed": seed}


def make_slowly(folder, marks, both_started):
    def make():
        (folder / f"made_by_{multiprocessing.current_process().pid}").touch()
        time.sleep(0.5)  # the other process asks meanwhile: it must wait, not train beside it
        return pair()

    both_started.wait(60)  # the two ask at once: the second asks while the first makes the pair
    vis, mot, prov = ModelCache(folder).get_or_make(KEY, make)
    marks.put((vis.model.weights.as_dict(), mot.model.weights.as_dict(), prov))


def test_racing_processes_make_a_pair_once_and_read_the_same_weights(tmp_path):
    ctx = multiprocessing.get_context("spawn")
    marks, both_started = ctx.Queue(), ctx.Barrier(2)
    procs = [ctx.Process(target=make_slowly, args=(tmp_path, marks, both_started)) for _ in range(2)]
    for p in procs:
        p.start()
    got = [marks.get(timeout=60) for _ in procs]
    for p in procs:
        p.join(30)
        assert p.exitcode == 0
    assert len(list(tmp_path.glob("made_by_*"))) == 1
    (v0, m0, p0), (v1, m1, p1) = got
    assert p0 == p1 == {"trained_here": True, "seed": 0}
    for a, b in ((v0, v1), (m0, m1)):
        assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
    made = pair()[0].model.weights.as_dict()
    assert all(np.array_equal(v0[k], made[k]) for k in made)  # exactly what was made, float64 kept


def test_a_new_key_or_a_corrupt_entry_is_made_again(tmp_path):
    cache, calls = ModelCache(tmp_path), []

    def make(seed):
        def f():
            calls.append(seed)
            return pair(seed)
        return f

    cache.get_or_make(KEY, make(0))
    assert cache.get_or_make(KEY, make(9))[2]["seed"] == 0 and calls == [0]  # read back, not made
    assert cache.get_or_make({**KEY, "letters": ["a", "c"]}, make(1))[2]["seed"] == 1 and calls == [0, 1]
    visual = next(tmp_path.glob(f"quick_{ModelCache.digest(KEY)}_visual.npz"))
    visual.write_bytes(b"not a model file")
    vis, _, prov = cache.get_or_make(KEY, make(2))
    assert calls == [0, 1, 2] and prov["seed"] == 2
    np.testing.assert_array_equal(vis.model.weights.as_dict()["h_init"], pair(2)[0].model.weights.as_dict()["h_init"])
    assert cache.get_or_make(KEY, make(3))[2]["seed"] == 2  # the remade entry is whole
