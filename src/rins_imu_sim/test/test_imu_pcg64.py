"""The inline PCG64 normals of the IMU kernel are numpy's, number for number.

numpy's ``Generator(PCG64).standard_normal`` is the reference: the same seed gives the
same doubles (compared with ``assert_array_equal``: the same integers from the same
128-bit recursion, through the same ziggurat tables and libm calls, so nothing may
differ by even one bit) and the same final state, so a kernel can hand the stream back.
"""
import numpy as np
import pytest

from rins_common.jit import njit
from rins_imu_sim import pcg64
from rins_imu_sim.pcg64 import restore, standard_normal, state_of, stream_of


@njit
def _fill(stream, out):
    for k in range(out.shape[0]):
        out[k] = standard_normal(stream)


def _generator(seed):
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed).spawn(4)[3]))


@pytest.mark.parametrize("seed", [0, 1, 12345, 2**63 + 7])
def test_draws_and_final_state_equal_numpys(seed):
    # 200 000 draws: ~2500 take the wedge and ~50 the tail branch of the ziggurat
    # (interpreted, numpy makes each draw from the uint64 stream: fewer)
    n = 200_000 if pcg64._COMPILED else 2_000
    gen = _generator(seed)
    stream = state_of(gen)
    out = np.empty(n)
    _fill(stream, out)
    np.testing.assert_array_equal(out, gen.standard_normal(n))
    np.testing.assert_array_equal(stream, state_of(gen))


def test_state_round_trip_and_interpreted_reference():
    gen = _generator(5)
    stream = state_of(gen)
    assert stream.dtype == np.uint64 and stream.shape == (4,)
    other = np.random.Generator(np.random.PCG64(99))
    restore(other, stream)
    np.testing.assert_array_equal(other.standard_normal(100), gen.standard_normal(100))
    # numpy itself, one draw at a time from the uint64 stream, is the same as the kernel's
    a, b = state_of(gen), state_of(gen)
    ref = [pcg64._standard_normal_numpy(a) for _ in range(300)]
    got = [standard_normal(b) for _ in range(300)]
    assert ref == got
    np.testing.assert_array_equal(a, b)


def test_stream_of_is_the_state_when_compiled():
    gen = _generator(8)
    s = stream_of(gen)
    if pcg64._COMPILED:
        np.testing.assert_array_equal(s, state_of(gen))
    else:
        assert s is gen
    first = standard_normal(s)
    assert first == _generator(8).standard_normal()


def test_refuses_other_bit_generators():
    with pytest.raises(ValueError, match="PCG64"):
        state_of(np.random.Generator(np.random.MT19937(1)))
