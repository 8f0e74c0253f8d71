"""finite_rows: the one-sum shortcut agrees with testing every number, overflow included."""

import warnings

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from graspopt.array_checks import finite_rows

_special = st.sampled_from([np.nan, np.inf, -np.inf, 1e308, -1e308, 0.0, 1.0])


@given(
    B=st.integers(0, 6),
    widths=st.lists(st.integers(1, 4), min_size=1, max_size=3),
    hits=st.lists(st.tuples(st.integers(0, 100), st.integers(0, 100), st.integers(0, 2), _special), max_size=6),
)
def test_finite_rows_equals_the_exact_row_test(B, widths, hits):
    rng = np.random.default_rng(B + 7 * len(hits))
    arrays = [rng.normal(size=(B, w)) for w in widths]
    for r, c, k, v in hits:  # NaN, infinities and numbers whose sum overflows, anywhere
        if B:
            a = arrays[k % len(arrays)]
            a[r % B, c % a.shape[1]] = v
    exact = np.ones(B, np.bool_)
    for a in arrays:
        exact &= np.isfinite(a).all(1)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no overflow / invalid-value warnings reach the user
        got = finite_rows(*arrays)
    assert got.dtype == np.bool_ and got.shape == (B,)
    assert np.array_equal(got, exact)


def test_finite_numbers_whose_sum_overflows_are_finite_rows():
    a = np.full((3, 2), 1e308)
    with np.errstate(over="ignore"):
        assert not np.isfinite(a.sum())
    assert finite_rows(a).all()
    a[1, 0] = np.nan
    assert finite_rows(a).tolist() == [True, False, True]
