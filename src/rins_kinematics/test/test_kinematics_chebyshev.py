"""Block Chebyshev integration (rins_kinematics.chebyshev) on functions with known integrals."""
import numpy as np
import pytest

from rins_common.units import NS
from rins_kinematics import chebyshev as cheb

W = np.array([0.7, 1.3, 2.1, 0.2, 3.0, 1.7])      # one angular frequency per row [rad/s]
P = np.array([0.1, 0.5, -0.3, 1.0, 2.0, -1.2])


def _coef(edges, n):
    """Coefficients (B, 6, n+1) of sin(W t + P) + 2 per block."""
    x = cheb.chebyshev_points(n)
    half = 0.5 * np.diff(edges) / NS
    t = (edges[:-1] / NS)[:, None] + half[:, None] * (1.0 + x[None, :])
    vals = np.sin(W[None, :, None] * t[:, None, :] + P[None, :, None]) + 2.0
    out = np.empty_like(vals)
    cheb.transform(vals, cheb.values_to_coefficients(n), out)
    return out


def _exact(a_ns, b_ns):
    """int_a^b sin(W t + P) + 2 dt, well conditioned: 2 sin(W m + P) sin(W T / 2) / W + 2 T."""
    dt = (b_ns - a_ns) / NS
    mid = a_ns / NS + 0.5 * dt
    return 2.0 * np.sin(W * mid + P) * np.sin(0.5 * W * dt) / W + 2.0 * dt


@pytest.mark.parametrize("grid", [False, True])
@pytest.mark.parametrize("rate_hz", [100.0, 3.0, 0.3])
def test_sample_integrals_are_exact_across_blocks_and_breakpoints(rate_hz, grid):
    """Samples inside a block, on its edges, across one edge and (0.3 Hz) across several
    blocks; a breakpoint inside a sample. 1 s blocks, n = 24: the bound of sin(3 t) is
    ``4 cosh(3 y) rho^-24 / (rho - 1)``, below 1e-14. With the grid table (100 Hz stamps on
    the 1 ms grid) and by the recurrence alone."""
    n = 24
    t = np.round(np.arange(0.0, 40.0, 1.0 / rate_hz) * NS).astype(np.int64) + 10 * NS
    edges = cheb.block_edges(int(t[0]), int(t[-1]), NS, np.array([int(17.3e9)]))
    assert edges[0] < t[0]
    coef = _coef(edges, n)
    anti, h1 = cheb.antiderivative(coef)
    half = (0.5 * np.diff(edges) / NS)[:, None]
    mean = np.ascontiguousarray(coef[:, :, 0])
    out_w, out_f = np.empty((len(t) - 1, 3)), np.empty((len(t) - 1, 3))
    tk = cheb.grid_table(NS, cheb.GRID_NS, n + 2) if grid else np.zeros((0, n + 2))
    cheb.sample_integrals(t, edges, mean, np.ascontiguousarray(anti.transpose(0, 2, 1)),
                          mean * 2.0 * half + half * h1, out_w, out_f, NS, tk)
    out = np.concatenate([out_w, out_f], axis=1)
    ref = np.array([_exact(a, b) for a, b in zip(t[:-1], t[1:])])
    np.testing.assert_allclose(out, ref, rtol=0, atol=2e-14 * max(1.0, 1.0 / rate_hz))


def test_left_values_are_left_limits_and_the_bound_holds():
    """At a block edge the value comes from the block ending there (the 5 offset of the next
    block is absent); between the nodes the interpolation error is within
    interpolation_bound, and within a factor 1e4 of it (the bound is not vacuous)."""
    n = 10
    edges = np.array([0, NS, 2 * NS], dtype=np.int64)
    coef = _coef(edges, n)
    coef[1] += 5.0 * (np.arange(n + 1) == 0)[None, :]     # second block offset by 5
    t = np.array([370_000_000, 810_000_000, NS, 3 * NS // 2], dtype=np.int64)
    out = np.empty((4, 6))
    cheb.left_values(t, edges, np.ascontiguousarray(coef.transpose(0, 2, 1)), out)
    exact = np.sin(W[None, :] * (t / NS)[:, None] + P[None, :]) + 2.0
    err = np.abs(out - exact)
    err[3] -= 5.0
    bound = cheb.interpolation_bound(lambda y: 1.0 + np.cosh(3.0 * y), 1.0, np.array([n]))[0]
    assert np.max(np.abs(err[:3])) <= bound
    assert np.max(np.abs(err[:3])) > 1e-4 * bound
    np.testing.assert_allclose(np.abs(err[3]), 0.0, atol=bound)


def test_choose_degree_prefers_cheap_blocks_and_refuses_the_impossible():
    block, n = cheb.choose_degree((lambda y: np.cosh(2.0 * y),), (1e-12,))
    assert block in cheb.BLOCK_NS_CANDIDATES and 8 <= n <= cheb.MAX_DEGREE
    with pytest.raises(ValueError):
        cheb.choose_degree((lambda y: np.exp(1e4 * y),), (1e-12,))
