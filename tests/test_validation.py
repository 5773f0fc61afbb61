"""The core's input checks (pcaif_model.validation): the finite test on both sides of its
small-array path, and the messages that name what was wrong."""

import numpy as np
import pytest

from pcaif_model.validation import SMALL_ARRAY, all_finite, check_array


@pytest.mark.parametrize("size", [1, 3, 6, SMALL_ARRAY, SMALL_ARRAY + 1, 500])
@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_all_finite_agrees_with_numpy_wherever_the_bad_value_is(size, dtype):
    rng = np.random.default_rng(size)
    arr = rng.normal(scale=1e3, size=(size,)).astype(dtype)
    assert all_finite(arr) and all_finite(arr.reshape(1, -1)) and all_finite(arr[::-1])
    for bad in (np.nan, np.inf, -np.inf):
        for where in {0, size // 2, size - 1}:
            a = arr.copy()
            a[where] = bad
            assert not all_finite(a), (bad, where)
            assert all_finite(a) == bool(np.isfinite(a).all())
    assert all_finite(np.full(size, np.finfo(dtype).max, dtype=dtype))  # large but finite


def test_all_finite_of_an_empty_array_and_of_integers():
    assert all_finite(np.zeros((0, 3)))
    assert all_finite(np.arange(5))


def test_check_array_counts_the_non_finite_values_and_names_the_quantity():
    m = np.zeros((1, 3))
    m[0, 1] = np.nan
    m[0, 2] = np.inf
    with pytest.raises(ValueError, match=r"motor command m contains 2 non-finite value\(s\)"):
        check_array("motor command m", m, (None, 3))
    big = np.zeros((4, 100))
    big[3, 99] = -np.inf
    with pytest.raises(ValueError, match=r"x contains 1 non-finite"):
        check_array("x", big)
    with pytest.raises(ValueError, match=r"has shape \(1, 3\), expected \(any, 2\)"):
        check_array("m", np.zeros((1, 3)), (None, 2))
