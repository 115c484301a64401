"""Allan deviation of increment records (ROS-free): the noise check of the IMU model.

IEEE Std 952 / 1293 notation: for a record of increments ``x_k`` (angle [rad] or
velocity [m/s]) over equal intervals ``dt``, the integrated signal is
``theta_k = sum_{i<=k} x_i`` and the overlapping Allan variance at ``tau = m dt`` is

    sigma^2(tau) = sum_k (theta_{k+2m} - 2 theta_{k+m} + theta_k)^2 / (2 tau^2 (N - 2m))

Theory for the model's noise terms (``sigma`` in rate units):

* white rate noise (ARW ``N``, VRW): ``sigma(tau) = N / sqrt(tau)`` (slope -1/2);
* rate random walk ``K``: ``sigma(tau) = K sqrt(tau / 3)`` (slope +1/2);
* first-order Gauss-Markov (``s``, ``tau_c``), see :func:`gauss_markov_adev`: rises
  like RRW for ``tau << tau_c``, falls like white noise for ``tau >> tau_c`` and is
  flat near its maximum (about ``0.62 s`` at ``tau = 1.89 tau_c``): the
  "bias instability" plateau.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def allan_deviation(increments: ArrayLike, dt_s: float, m: ArrayLike) -> NDArray:
    """Overlapping Allan deviation of a record of increments.

    Parameters
    ----------
    increments : (N,) or (N, K)
        Increments per interval (angle or velocity), equally spaced by ``dt_s``.
    dt_s : float
        Sample interval [s].
    m : (M,) int
        Cluster sizes; ``tau = m * dt_s``. Each must satisfy ``1 <= m <= N // 2``.

    Returns
    -------
    adev : (M,) or (M, K)
        Allan deviation in rate units (increment unit per second).
    """
    x = np.asarray(increments, dtype=float)
    theta = np.concatenate([np.zeros((1,) + x.shape[1:]), np.cumsum(x, axis=0)], axis=0)
    n = len(x)
    out = []
    for mm in np.atleast_1d(np.asarray(m, dtype=np.int64)):
        if not 1 <= mm <= n // 2:
            raise ValueError(f"cluster size {mm} outside 1..{n // 2}")
        d = theta[2 * mm:] - 2.0 * theta[mm:-mm] + theta[:-2 * mm]
        tau = mm * dt_s
        out.append(np.sqrt(np.mean(d * d, axis=0) / (2.0 * tau * tau)))
    return np.array(out)


def gauss_markov_adev(tau_s: ArrayLike, sigma: float, tau_c_s: float) -> NDArray:
    """Theoretical Allan deviation of a first-order Gauss-Markov rate process.

    ``sigma^2(T) = (q tau_c^2 / T) [1 - tau_c / (2 T) (3 - 4 e^{-T/tau_c} + e^{-2T/tau_c})]``
    with ``q = 2 sigma^2 / tau_c`` (IEEE Std 952-1997, annex C).
    """
    t = np.asarray(tau_s, dtype=float)
    q = 2.0 * sigma * sigma / tau_c_s
    x = t / tau_c_s
    bracket = 1.0 - (3.0 - 4.0 * np.exp(-x) + np.exp(-2.0 * x)) / (2.0 * x)
    return np.sqrt(q * tau_c_s * tau_c_s / t * bracket)


__all__ = ["allan_deviation", "gauss_markov_adev"]
