"""Block Chebyshev quadrature: exact increments of a smooth integrand sampled coarsely (ROS-free).

The IMU truth of a moving vehicle (:class:`rins_kinematics.truth.VehicleTruth`) needs the
integrals of the block's angular rate and specific force over every sample interval
(100 Hz, days). The integrand is smooth between the breakpoints of the gimbal schedule and
of the vehicle's route but costly to evaluate, so instead of a quadrature rule per sample
it is interpolated once per *block* and integrated exactly:

* the time axis is cut into blocks at the multiples of a block length ``L`` (integer ns,
  anchored at t = 0) and at every breakpoint, so a block is a fixed interval of absolute
  time, the same whichever chunk of samples asks for it (chunk invariance);
* in each block the integrand (six components) is evaluated at the ``n + 1`` Chebyshev
  points of the second kind ``x_j = cos(pi j / n)`` and replaced by its interpolant
  ``p(x) = sum c_k T_k(x)`` (coefficients by the discrete cosine transform);
* the integral over any part ``[x0, x1]`` of a block is ``c_0 T + (L/2) (H(x1) - H(x0))``
  with ``H`` the antiderivative of ``p - c_0`` (Chebyshev coefficients
  ``C_k = (c_{k-1} - c_{k+1}) / 2k``, ``H(-1) = 0``), evaluated by Clenshaw's recurrence: one
  evaluation per sample stamp. The constant part ``c_0`` is kept apart so that the
  subtraction of two antiderivative values cancels only the variation of the integrand,
  not gravity.
* a stamp on the 1 ms grid (:data:`GRID_NS`) of a whole block takes ``H`` from a table
  of ``T_k`` at the grid's points (:func:`grid_table`): a fixed-order dot product of the
  coefficients, about three times cheaper than the recurrence, and, being a function of
  the stamp alone, the same for any chunk of stamps.

Error bound (chooses ``n`` and ``L``)
-------------------------------------
For a function analytic in the Bernstein ellipse ``E_rho`` (foci at the block ends, semi-axes
summing to ``rho`` half-lengths) and bounded there by ``M(rho)``, the interpolant in
Chebyshev points satisfies ``|f - p| <= 4 M(rho) rho^-n / (rho - 1)`` (Trefethen,
*Approximation Theory and Approximation Practice*, Thm 8.2). ``E_rho`` lies in the strip
``|Im t| <= Y = (L/4)(rho - 1/rho)``; the callers bound the integrand there from the
sinusoids it is made of (``|sin(w (t + iy))| <= cosh(w y)``, a rotation by a complex angle
has operator norm ``exp(|Im angle|)``). :func:`choose_degree` minimises the bound over
``rho`` for each candidate ``(L, n)`` and takes the cheapest pair whose bound is below the
tolerance. The increment over a sample of length ``T`` is then within ``T`` times that
bound of the exact integral.
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from rins_common.jit import njit
from rins_common.units import NS

#: Candidate block lengths [ns] (the cheapest one that meets the bound is used).
BLOCK_NS_CANDIDATES: tuple[int, ...] = (62_500_000, 125_000_000, 250_000_000, 500_000_000,
                                        1_000_000_000, 2_000_000_000, 4_000_000_000)
#: Spacing of the grid of :func:`grid_table` [ns]: stamps on a 1 ms grid (every rate that
#: divides 1000 Hz) read ``H`` from the table; a pure function of the stamp, so any chunk
#: of stamps gets the same numbers.
GRID_NS: int = 1_000_000
#: Highest interpolation degree considered.
MAX_DEGREE: int = 64
#: Relative cost of one integrand evaluation and of one degree of the antiderivative per
#: stamp at 100 Hz (measured on the kernels: ~0.5 us per node for the trajectory, the
#: gimbal and the transform; ~4 ns per degree and stamp).
COST_EVAL: float = 1.0
COST_STAMP_DEGREE: float = 100.0 * 0.004 / 0.5


def chebyshev_points(n: int) -> NDArray:
    """The ``n + 1`` Chebyshev points of the second kind on [-1, 1], ``cos(pi j / n)``."""
    return np.cos(np.pi * np.arange(n + 1) / n)


def values_to_coefficients(n: int) -> NDArray:
    """Matrix (n+1, n+1) mapping values at :func:`chebyshev_points` to ``c_k`` (DCT-I)."""
    j = np.arange(n + 1)
    m = np.cos(np.pi * np.outer(j, j) / n) * (2.0 / n)
    m[:, 0] *= 0.5
    m[:, n] *= 0.5
    m[0, :] *= 0.5
    m[n, :] *= 0.5
    return m


def interpolation_bound(bound: Callable[[NDArray], NDArray], length_s: float,
                        degrees: NDArray) -> NDArray:
    """Bound on ``|f - p|`` of the degree-``n`` interpolants on a block of ``length_s`` [s].

    ``bound(y)`` (vectorised) bounds ``|f|`` on the strip ``|Im t| <= y`` [s]; the bound
    ``4 M rho^-n / (rho - 1)`` is minimised over ``rho`` for each of ``degrees`` (D,).
    """
    rho = np.geomspace(1.02, 200.0, 400)
    y = 0.25 * length_s * (rho - 1.0 / rho)
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        m = np.asarray(bound(y), dtype=float)
        log_err = (np.log(4.0 * m / (rho - 1.0))[None, :]
                   - np.asarray(degrees, dtype=float)[:, None] * np.log(rho)[None, :])
    log_err = np.where(np.isfinite(log_err), log_err, np.inf)
    return np.exp(np.min(log_err, axis=1))


def choose_degree(bounds: tuple[Callable[[NDArray], NDArray], ...], tols: tuple[float, ...],
                  max_length_ns: int | None = None) -> tuple[int, int]:
    """Cheapest ``(block_ns, degree)`` whose interpolation bound meets every tolerance.

    Parameters
    ----------
    bounds : tuple of callables
        ``bound(y)``: bound of one integrand (e.g. the angular rate) on ``|Im t| <= y``
        (vectorised over ``y``).
    tols : tuple of float
        The largest interpolation error allowed for each (same units).
    max_length_ns : int, optional
        Longest block allowed.

    Raises
    ------
    ValueError
        When no candidate meets the tolerances (a motion far too fast for the blocks).
    """
    degrees = np.arange(4, MAX_DEGREE + 1)
    best: tuple[float, int, int] | None = None
    for block_ns in BLOCK_NS_CANDIDATES:
        if max_length_ns is not None and block_ns > max_length_ns:
            continue
        length = block_ns / NS
        ok = np.ones(len(degrees), dtype=bool)
        for b, tol in zip(bounds, tols):
            ok &= interpolation_bound(b, length, degrees) <= tol
        if not np.any(ok):
            continue
        n = int(degrees[np.argmax(ok)])
        cost = COST_EVAL * (n + 1) / length + COST_STAMP_DEGREE * (n + 2)
        if best is None or cost < best[0]:
            best = (cost, block_ns, n)
    if best is None:
        raise ValueError("no block length meets the interpolation tolerance (motion too fast)")
    return best[1], best[2]


def block_edges(t0_ns: int, t1_ns: int, block_ns: int, breakpoints: NDArray) -> NDArray:
    """Edges of the blocks covering ``[t0_ns, t1_ns]`` and the instant before ``t0_ns``.

    The multiples of ``block_ns`` and the ``breakpoints`` (absolute, any order) cut the time
    axis; the first block starts strictly before ``t0_ns`` (unless it is 0) so that a left
    limit at ``t0_ns`` is available.
    """
    lo = ((t0_ns - 1) // block_ns) * block_ns if t0_ns > 0 else 0
    hi = -(-t1_ns // block_ns) * block_ns
    grid = np.arange(lo, hi + 1, block_ns, dtype=np.int64)
    bps = np.asarray(breakpoints, dtype=np.int64)
    bps = bps[(bps > lo) & (bps < hi)]
    return np.union1d(grid, bps)


def antiderivative(coef: NDArray) -> tuple[NDArray, NDArray]:
    """Antiderivative coefficients of ``p - c_0`` with ``H(-1) = 0``, and ``H(1)``.

    ``coef`` (..., n+1) Chebyshev coefficients (last axis); returns
    ``(H (..., n+2), H(1) (...))``.
    """
    n1 = coef.shape[-1]
    c = np.concatenate([coef, np.zeros(coef.shape[:-1] + (2,))], axis=-1)
    c[..., 0] = 0.0
    h = np.zeros(coef.shape[:-1] + (n1 + 1,))
    k = np.arange(1, n1 + 1)
    h[..., 1:] = (c[..., k - 1] - c[..., k + 1]) / (2.0 * k)
    sign = np.where(k % 2 == 1, -1.0, 1.0)             # T_k(-1) = (-1)^k
    h[..., 0] = -np.sum(h[..., 1:] * sign, axis=-1)
    return h, np.sum(h, axis=-1)


@njit
def transform(vals, m, out):
    """``out[b, r] = m @ vals[b, r]`` for values (B, R, K) at the Chebyshev points and
    :func:`values_to_coefficients` ``m`` (K, K): a fixed order of summation, so a block's
    coefficients do not depend on how many blocks are transformed together (BLAS may
    reorder)."""
    kk = m.shape[0]
    for b in range(vals.shape[0]):
        for r in range(vals.shape[1]):
            for k in range(kk):
                acc = 0.0
                for j in range(kk):
                    acc += m[k, j] * vals[b, r, j]
                out[b, r, k] = acc


@njit
def clenshaw(c, x, out, b1, b2):
    """``out[r] = sum_k c[k, r] T_k(x)`` for each column ``r`` of ``c`` (K, R); ``b1``,
    ``b2`` (R,) scratch."""
    nr = c.shape[1]
    for r in range(nr):
        b1[r] = 0.0
        b2[r] = 0.0
    x2 = 2.0 * x
    for k in range(c.shape[0] - 1, 0, -1):
        for r in range(nr):
            b = c[k, r] + x2 * b1[r] - b2[r]
            b2[r] = b1[r]
            b1[r] = b
    for r in range(nr):
        out[r] = c[0, r] + x * b1[r] - b2[r]


@njit
def clenshaw6(c, x, out):
    """:func:`clenshaw` for six columns with the recurrence in registers."""
    a0 = a1 = a2 = a3 = a4 = a5 = 0.0
    z0 = z1 = z2 = z3 = z4 = z5 = 0.0
    x2 = 2.0 * x
    for k in range(c.shape[0] - 1, 0, -1):
        n0 = c[k, 0] + x2 * a0 - z0
        n1 = c[k, 1] + x2 * a1 - z1
        n2 = c[k, 2] + x2 * a2 - z2
        n3 = c[k, 3] + x2 * a3 - z3
        n4 = c[k, 4] + x2 * a4 - z4
        n5 = c[k, 5] + x2 * a5 - z5
        z0, z1, z2, z3, z4, z5 = a0, a1, a2, a3, a4, a5
        a0, a1, a2, a3, a4, a5 = n0, n1, n2, n3, n4, n5
    out[0] = c[0, 0] + x * a0 - z0
    out[1] = c[0, 1] + x * a1 - z1
    out[2] = c[0, 2] + x * a2 - z2
    out[3] = c[0, 3] + x * a3 - z3
    out[4] = c[0, 4] + x * a4 - z4
    out[5] = c[0, 5] + x * a5 - z5


def grid_table(block_ns: int, step_ns: int, n_coef: int) -> NDArray:
    """``T_k(x_m)`` (M + 1, n_coef) at the points ``x_m = 2 m / M - 1`` of a block of
    ``block_ns`` cut into ``M = block_ns / step_ns`` steps; (0, n_coef) when ``step_ns``
    does not divide the block (then every stamp takes the recurrence)."""
    if step_ns <= 0 or block_ns % step_ns:
        return np.zeros((0, n_coef))
    m = block_ns // step_ns
    x = (np.arange(m + 1) * step_ns) / NS / (0.5 * block_ns / NS) - 1.0
    tk = np.empty((m + 1, n_coef))
    tk[:, 0] = 1.0
    if n_coef > 1:
        tk[:, 1] = x
    for k in range(2, n_coef):
        tk[:, k] = 2.0 * x * tk[:, k - 1] - tk[:, k - 2]
    return tk


@njit
def _antiderivative_at(anti, j, s, e0, e1, block_ns, tk, out):
    """``H`` of block ``j`` (``anti[j]`` (K, 6)) at the stamp ``s`` of the block
    ``[e0, e1]``: from the grid table ``tk`` (:data:`GRID_NS`) when the block is whole and
    ``s`` on its grid, else by :func:`clenshaw6`."""
    off = s - e0
    row = off // GRID_NS            # a constant divisor: a multiply, not a division
    if tk.shape[0] > 0 and e1 - e0 == block_ns and row * GRID_NS == off:
        h0 = h1 = h2 = h3 = h4 = h5 = 0.0
        for k in range(anti.shape[1]):
            w = tk[row, k]
            h0 += w * anti[j, k, 0]
            h1 += w * anti[j, k, 1]
            h2 += w * anti[j, k, 2]
            h3 += w * anti[j, k, 3]
            h4 += w * anti[j, k, 4]
            h5 += w * anti[j, k, 5]
        out[0], out[1], out[2], out[3], out[4], out[5] = h0, h1, h2, h3, h4, h5
    else:
        half = 0.5 * (e1 - e0) / NS
        clenshaw6(anti[j], off / NS / half - 1.0, out)


@njit
def sample_integrals(t, edges, mean, anti, total, out_w, out_f, block_ns, tk):
    """Integrals over ``[t[i], t[i+1]]`` of the blockwise interpolants (module doc).

    ``edges`` (B+1,) int64 block edges covering ``t``; per block ``mean`` (B, 6) = ``c_0``,
    ``anti`` (B, K, 6) antiderivative coefficients, ``total`` (B, 6) the block's integral.
    Writes columns 0-2 to ``out_w`` (N, 3) and 3-5 to ``out_f`` (N, 3) (two contiguous
    arrays: the angle and velocity increments as their consumers take them). The
    antiderivative value at a stamp inside a block is evaluated
    once and reused by the next sample (the same number as evaluating it again). ``tk`` =
    :func:`grid_table` of ``(block_ns, GRID_NS, K)``: where the stamp is on the grid of a
    whole block it is read from the table (:func:`_antiderivative_at`); a (0, K) ``tk``
    takes the recurrence everywhere.
    """
    nb = edges.shape[0] - 1
    nr = mean.shape[1]
    h0 = np.zeros(nr)
    h1 = np.zeros(nr)
    acc = np.zeros(nr)
    j = 0
    while j < nb - 1 and edges[j + 1] <= t[0]:
        j += 1
    cached = False
    for i in range(t.shape[0] - 1):
        a = t[i]
        b = t[i + 1]
        e1 = edges[j + 1]
        if cached and b < e1:
            # the usual sample: inside the block whose antiderivative at its start is in
            # h0; the general loop below would form the same numbers
            _antiderivative_at(anti, j, b, edges[j], e1, block_ns, tk, h1)
            dt = (b - a) / NS
            half = 0.5 * (e1 - edges[j]) / NS
            for r in range(3):
                out_w[i, r] = mean[j, r] * dt + half * (h1[r] - h0[r])
                out_f[i, r] = mean[j, 3 + r] * dt + half * (h1[3 + r] - h0[3 + r])
            for r in range(nr):
                h0[r] = h1[r]
            continue
        for r in range(nr):
            acc[r] = 0.0
        s = a
        while True:
            e0 = edges[j]
            e1 = edges[j + 1]
            end = b if b < e1 else e1
            if s == e0 and end == e1:
                for r in range(nr):
                    acc[r] += total[j, r]
            else:
                half = 0.5 * (e1 - e0) / NS
                if s == e0:
                    for r in range(nr):
                        h0[r] = 0.0
                elif not cached:
                    _antiderivative_at(anti, j, s, e0, e1, block_ns, tk, h0)
                _antiderivative_at(anti, j, end, e0, e1, block_ns, tk, h1)
                dt = (end - s) / NS
                for r in range(nr):
                    acc[r] += mean[j, r] * dt + half * (h1[r] - h0[r])
            cached = False
            if end == b:
                if b < e1:
                    for r in range(nr):
                        h0[r] = h1[r]
                    cached = True
                elif j < nb - 1:
                    j += 1
                break
            s = e1
            j += 1
        for r in range(3):
            out_w[i, r] = acc[r]
            out_f[i, r] = acc[3 + r]


@njit
def left_values(t, edges, coef, out):
    """Interpolant values at the stamps ``t`` (N,) as left limits (the block ending there),
    except at t = 0 (the first block's start). ``coef`` (B, K, R); writes ``out`` (N, R)."""
    nb = edges.shape[0] - 1
    b1 = np.zeros(coef.shape[2])
    b2 = np.zeros(coef.shape[2])
    j = 0
    for i in range(t.shape[0]):
        s = t[i]
        while j < nb - 1 and edges[j + 1] < s:
            j += 1
        e0 = edges[j]
        half = 0.5 * (edges[j + 1] - e0) / NS
        clenshaw(coef[j], (s - e0) / NS / half - 1.0, out[i], b1, b2)


__all__ = ["chebyshev_points", "values_to_coefficients", "interpolation_bound",
           "choose_degree", "block_edges", "antiderivative", "transform", "clenshaw",
           "clenshaw6", "sample_integrals", "grid_table", "GRID_NS",
           "left_values", "BLOCK_NS_CANDIDATES", "MAX_DEGREE"]
