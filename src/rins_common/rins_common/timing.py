"""Sample times: the one helper every package uses for stamps (ROS-free).

Lives in rins_common because every package needs it (the IMU simulator, the turntable
node that publishes the gimbal at the same stamps, the INS, the batch engine) and
rins_imu_sim already depends on rins_turntable (a package dependency cycle otherwise).

IMU sample ``k`` (k = 1, 2, ...) is stamped ``t_k = round(k * 1e9 / rate_hz)``
integer nanoseconds and covers the interval ``[t_{k-1}, t_k]`` (``t_0 = 0``).
Computing every stamp from ``k`` (never by accumulating ``dt``) keeps them exact
for any rate and any chunking: the stamp of a sample does not depend on how the
samples were produced.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from rins_common.units import NS


def sample_times_ns(rate_hz: float, k0: int, k1: int) -> NDArray:
    """Stamps ``t_k = round(k * 1e9 / rate_hz)`` [ns] for ``k0 <= k < k1``, int64.

    Parameters
    ----------
    rate_hz : float
        IMU sample rate [Hz], > 0.
    k0, k1 : int
        Half-open range of sample numbers (``k0 = 0`` gives ``t_0 = 0``, the start).

    Returns
    -------
    t_ns : (k1 - k0,) int64
        Stamps [ns]. The interval of sample k is ``[t_{k-1}, t_k]``, so the times of
        samples ``k0+1 .. k1-1`` *with their interval starts* are
        ``sample_times_ns(rate_hz, k0, k1)`` (length N + 1 for N samples).

    Notes
    -----
    The quotient is formed in exact rational arithmetic when ``1e9 / rate_hz`` is
    an integer or ``rate_hz`` is an integer (every practical rate), so
    ``round`` never sees a floating-point product: ``k * 1e9 // rate`` with
    round-half-up on the exact remainder. Other rates fall back to float64, whose
    error (``k * 1e9 / rate_hz`` < 2^53 for any run shorter than ~100 days at
    2 kHz) is far below half a nanosecond.
    """
    if not rate_hz > 0:
        raise ValueError(f"rate_hz must be > 0, got {rate_hz!r}")
    if k1 < k0:
        raise ValueError(f"empty or reversed range k0={k0}, k1={k1}")
    return stamps_of(rate_hz, np.arange(int(k0), int(k1), dtype=np.int64))


def stamps_of(rate_hz: float, k: NDArray) -> NDArray:
    """Stamps ``t_k`` [ns] of the sample numbers ``k`` (int64 array, any order)."""
    k = np.asarray(k, dtype=np.int64)
    r = float(rate_hz)
    if r.is_integer():
        ri = int(r)
        # exact: round(k * NS / ri), ties rounded up (k, NS, ri > 0)
        return (k * NS + ri // 2) // ri
    return np.round(k * (NS / r)).astype(np.int64)


def sample_counts(rate_hz: float, t_ns: NDArray) -> NDArray:
    """Vectorised :func:`sample_index`: samples with stamp ``<= t_ns`` (int64, t >= 0)."""
    t = np.asarray(t_ns, dtype=np.int64)
    k = np.floor(t * (float(rate_hz) / NS)).astype(np.int64) + 1
    # the float estimate is at most one step off; correct it against the exact stamps
    k = np.where(stamps_of(rate_hz, k) > t, k - 1, k)
    k = np.where(stamps_of(rate_hz, k + 1) <= t, k + 1, k)
    return k


def stamp_ns(rate_hz: float, k: int) -> int:
    """Stamp ``t_k`` [ns] of one sample number, in plain integers (the same value as
    :func:`stamps_of`; per-sample callers avoid numpy's overhead on one element)."""
    r = float(rate_hz)
    if r.is_integer():
        ri = int(r)
        return (int(k) * NS + ri // 2) // ri
    return int(np.round(int(k) * (NS / r)))


def sample_index(rate_hz: float, t_ns: int) -> int:
    """Largest sample number ``k`` with ``t_k <= t_ns`` (0 before the first sample).

    Used by producers to find the samples a clock step releases.
    """
    if t_ns < 0:
        return -1
    k = int(t_ns * float(rate_hz) // NS) + 1
    # correct the float estimate against the exact stamps (at most one step off)
    while k > 0 and stamp_ns(rate_hz, k) > t_ns:
        k -= 1
    while stamp_ns(rate_hz, k + 1) <= t_ns:
        k += 1
    return k


__all__ = ["sample_times_ns", "stamps_of", "stamp_ns", "sample_index", "sample_counts"]
