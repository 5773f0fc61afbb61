"""Model files: round trip, versions, shapes, corruption."""

import json

import numpy as np
import pytest

from pcaif_model.arm import ArmConfig
from pcaif_model.models import (
    FORMAT_VERSION,
    ModelFile,
    ModelFileError,
    load_model,
    save_model,
)
from pcaif_model.pcrnn import PCRNN
from pcaif_model.pcrnn_parameters import PCRNNConfig


def make(kind="motor"):
    cfg = PCRNNConfig(n_hidden=10, n_causes=2, n_out=3 if kind == "motor" else 2, tau=4.0)
    return ModelFile(model=PCRNN.random(cfg, 0), kind=kind, letters=("a", "b"), arm=ArmConfig() if kind == "motor" else None,
                     info={"seed": 0})


def test_round_trip_keeps_weights_config_letters_arm(tmp_path):
    mf = make()
    p = save_model(tmp_path / "m.npz", mf)
    back = load_model(p, kind="motor")
    assert back.model.config == mf.model.config
    assert back.letters == ("a", "b") and back.arm == ArmConfig() and back.info == {"seed": 0}
    for name, arr in mf.model.weights.as_dict().items():
        np.testing.assert_array_equal(getattr(back.model.weights, name), arr)
    assert back.label("b") == 1
    with pytest.raises(ValueError, match="letter 'z' is not one"):
        back.label("z")
    assert list(tmp_path.iterdir()) == [p]  # no temporary file left behind


def rewrite(path, out, **changes):
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    meta = json.loads(str(arrays["meta"]))
    for k, v in changes.items():
        if k in meta:
            meta[k] = v
        else:
            arrays[k] = v
    arrays["meta"] = np.array(json.dumps(meta))
    np.savez(out, **arrays)


def test_other_format_version_is_refused(tmp_path):
    p = save_model(tmp_path / "m.npz", make())
    rewrite(p, tmp_path / "v2.npz", format_version=FORMAT_VERSION + 1)
    with pytest.raises(ModelFileError, match=f"format version {FORMAT_VERSION + 1}, this pcaif reads version {FORMAT_VERSION}"):
        load_model(tmp_path / "v2.npz")


def test_wrong_shape_is_refused(tmp_path):
    p = save_model(tmp_path / "m.npz", make())
    rewrite(p, tmp_path / "bad.npz", w_p=np.zeros((10, 4)))
    with pytest.raises(ModelFileError, match=r"w_p has shape \(10, 4\), expected \(10, 5\)"):
        load_model(tmp_path / "bad.npz")


def test_kind_missing_and_corrupt_files(tmp_path):
    p = save_model(tmp_path / "m.npz", make("visual"))
    with pytest.raises(ModelFileError, match="holds a visual model, expected a motor model"):
        load_model(p, kind="motor")
    with pytest.raises(ModelFileError, match="model file not found"):
        load_model(tmp_path / "missing.npz")
    broken = tmp_path / "broken.npz"
    broken.write_bytes(p.read_bytes()[:200])
    with pytest.raises(ModelFileError, match="broken.npz is not a readable model file"):
        load_model(broken)
    plain = tmp_path / "plain.npz"
    np.savez(plain, x=np.zeros(2))
    with pytest.raises(ModelFileError, match="no 'meta' entry"):
        load_model(plain)


def test_letters_must_match_the_causes(tmp_path):
    mf = make()
    mf.letters = ("a",)
    with pytest.raises(ValueError, match="1 letters for 2 hidden causes"):
        save_model(tmp_path / "m.npz", mf)


def test_shipped_models_load(shipped_visual, shipped_motor):
    assert shipped_visual.letters == shipped_motor.letters == ("a", "b", "c")
    assert shipped_visual.model.config.n_hidden == 100 and shipped_motor.model.config.n_out == 3
    assert "pcaif train-visual" in shipped_visual.info["command"]
    assert "pcaif train-motor" in shipped_motor.info["command"]
