"""Character Trajectories: both layouts, preprocessing, splits, errors."""

import numpy as np
import pytest
import scipy.io

from pcaif_model.data import DATA_ENV, letter_split, load_character_trajectories
from pcaif_model.preprocessing import (
    ALPHABET,
    DataError,
    Preprocessing,
    parse_letters,
    preprocess,
)


def test_labelled_half_loads_with_its_letters(dataset):
    assert dataset.layout == "labelled"
    assert len(dataset.raw) == 1429
    counts = {c: int(np.sum(dataset.letters == c)) for c in "abcz"}
    assert counts == {"a": 83, "b": 84, "c": 66, "z": 93}


def write_uci_layout(path, dataset):
    """The UCI download's layout: mixout cell array and consts struct with charlabels and key."""
    key = sorted(set(dataset.letters.tolist()))
    labels = np.array([key.index(c) + 1 for c in dataset.letters])
    cells = np.empty((1, len(dataset.raw)), dtype=object)
    for i, r in enumerate(dataset.raw):
        cells[0, i] = r
    keyarr = np.empty((1, len(key)), dtype=object)
    for i, c in enumerate(key):
        keyarr[0, i] = c
    consts = {"charlabels": labels[None, :].astype(float), "key": keyarr}
    scipy.io.savemat(path, {"mixout": cells, "consts": consts})


def test_uci_layout_gives_the_same_trajectories(tmp_path, dataset):
    path = tmp_path / "mixoutALL_shifted.mat"
    write_uci_layout(path, dataset)
    uci = load_character_trajectories(path)
    assert uci.layout == "uci"
    np.testing.assert_array_equal(uci.letters, dataset.letters)
    a = letter_split(uci, "ab")
    b = letter_split(dataset, "ab")
    np.testing.assert_array_equal(a.train, b.train)
    np.testing.assert_array_equal(a.test, b.test)


def test_preprocessing_matches_the_authors(dataset):
    raw = dataset.raw[0]
    traj = preprocess(raw)
    keep = ~np.all(raw == 0, axis=0)
    pos = np.cumsum(raw[:2, keep], axis=1)
    L = pos.shape[1]
    assert traj.shape == (60, 2)
    np.testing.assert_allclose(traj[17], pos[:, (17 * L) // 60] / 10)
    np.testing.assert_allclose(traj[0], pos[:, 0] / 10)
    split = letter_split(dataset, "abc")
    assert np.abs(split.train[:, 0]).max() < 0.1  # every letter starts close to (0, 0)
    assert split.train.min() > -7 and split.train.max() < 4


def test_split_protocol(dataset):
    s = letter_split(dataset, ("c", "a"), n_train=20, n_test=20)
    assert s.train.shape == (40, 60, 2) and s.test.shape == (40, 60, 2)
    assert s.train_labels.tolist() == [0] * 20 + [1] * 20
    first_c = np.flatnonzero(dataset.letters == "c")[:40]
    np.testing.assert_array_equal(s.train[0], preprocess(dataset.raw[first_c[0]]))
    np.testing.assert_array_equal(s.test[0], preprocess(dataset.raw[first_c[20]]))
    s1, s2 = letter_split(dataset, "ab", seed=4), letter_split(dataset, "ab", seed=4)
    np.testing.assert_array_equal(s1.train, s2.train)
    assert not np.array_equal(s1.train, letter_split(dataset, "ab", seed=5).train)
    # train and test never share a sample
    def flat(a):
        return {x.tobytes() for x in a}
    assert not flat(s1.train) & flat(s1.test)
    s16 = letter_split(dataset, "abcdeghlmnopqrsu")
    assert s16.train.shape[0] == 320 and len(s16.letters) == 16


def test_split_errors(dataset):
    with pytest.raises(ValueError, match=r"letters \['f'\] are not in the data set"):
        letter_split(dataset, "af")
    with pytest.raises(ValueError, match="fewer than 50 \\+ 20"):
        letter_split(dataset, "h", n_train=50)
    with pytest.raises(ValueError, match="repeat"):
        letter_split(dataset, "aa")
    with pytest.raises(ValueError, match="steps"):
        Preprocessing(steps=1)


def test_missing_file_says_where_it_looked_and_how_to_get_it(tmp_path, monkeypatch):
    with pytest.raises(DataError, match="data file not found.*UCI.*Character Trajectories.*--data"):
        load_character_trajectories(tmp_path / "nope.mat")
    monkeypatch.setenv(DATA_ENV, str(tmp_path / "also-missing.mat"))
    with pytest.raises(DataError, match=r"\$PCAIF_DATA names .*also-missing.mat"):
        load_character_trajectories()


def test_wrong_layout_names_the_keys_found(tmp_path):
    p = tmp_path / "other.mat"
    scipy.io.savemat(p, {"foo": np.zeros(3), "bar": np.ones(2)})
    with pytest.raises(DataError, match=r"found \['bar', 'foo'\]"):
        load_character_trajectories(p)


def test_corrupt_file_is_a_clear_error(tmp_path, data_path):
    p = tmp_path / "truncated.mat"
    p.write_bytes(data_path.read_bytes()[:5000])
    with pytest.raises(DataError, match="truncated.mat"):
        load_character_trajectories(p)
    q = tmp_path / "garbage.mat"
    q.write_bytes(b"not a matlab file at all" * 10)
    with pytest.raises(DataError, match="cannot read .*garbage.mat"):
        load_character_trajectories(q)


def test_letters_are_written_as_a_list_a_word_or_all():
    assert parse_letters("a,b,c") == parse_letters("abc") == parse_letters(" a, b, c ") == ("a", "b", "c")
    assert parse_letters("all") == tuple(ALPHABET)
    for bad in ("a,,b", "a,b,", "", "a,bc", "ab,c"):
        with pytest.raises(ValueError, match="single characters"):
            parse_letters(bad)
