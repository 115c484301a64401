"""Sample stamps: t_k = round(k * 1e9 / rate_hz) exactly, for any rate and chunking."""
from fractions import Fraction

import numpy as np
import pytest

from rins_common.timing import stamp_ns
from rins_imu_sim.timing import sample_index, sample_times_ns


def _exact(rate, k):
    # round half up on exact rationals (the helper's documented rounding)
    q = Fraction(k) * Fraction(10**9) / Fraction(rate)
    return int(q + Fraction(1, 2)) if q.denominator != 1 else int(q)


@pytest.mark.parametrize("rate", [1.0, 3.0, 7.0, 100.0, 128.0, 400.0, 1000.0, 1999.0, 2000.0])
def test_stamps_equal_exact_rational_rounding(rate):
    ks = list(range(0, 50)) + [10**6 + 1, 10**8 + 7, 86400 * 2000 * 14]
    got = [int(sample_times_ns(rate, k, k + 1)[0]) for k in ks]
    assert got == [_exact(rate, k) for k in ks]
    # the plain-integer form of one stamp (per-sample callers) is the same number
    assert [stamp_ns(rate, k) for k in ks] == got


@pytest.mark.parametrize("rate", [100.0, 33.3, 7.0])
def test_chunked_stamps_equal_one_call(rate):
    whole = sample_times_ns(rate, 0, 10_001)
    parts = np.concatenate([sample_times_ns(rate, a, b) for a, b in
                            [(0, 1), (1, 999), (999, 5000), (5000, 10_001)]])
    np.testing.assert_array_equal(parts, whole)
    assert whole.dtype == np.int64 and whole[0] == 0


def test_non_integer_rate_is_within_half_a_nanosecond():
    rate = 33.3
    k = np.arange(0, 1_000_000, 9973)
    t = sample_times_ns(rate, 0, 1_000_000)[k]
    exact = [Fraction(int(kk)) * 10**9 / Fraction(rate) for kk in k]
    assert max(abs(Fraction(int(a)) - b) for a, b in zip(t, exact)) <= Fraction(1, 2)


@pytest.mark.parametrize("rate", [7.0, 200.0, 33.3])
def test_sample_index_finds_the_last_released_sample(rate):
    t = sample_times_ns(rate, 0, 100)
    for k in range(1, 99):
        assert sample_index(rate, int(t[k])) == k
        assert sample_index(rate, int(t[k]) - 1) == k - 1
    assert sample_index(rate, 0) == 0
    assert sample_index(rate, -5) == -1
    k = 86400 * 14 * int(rate)          # two weeks in: the float estimate is still corrected
    t_k = stamp_ns(rate, k)
    assert sample_index(rate, t_k) == k and sample_index(rate, t_k - 1) == k - 1


def test_bad_arguments():
    with pytest.raises(ValueError):
        sample_times_ns(0.0, 0, 10)
    with pytest.raises(ValueError):
        sample_times_ns(100.0, 10, 5)
