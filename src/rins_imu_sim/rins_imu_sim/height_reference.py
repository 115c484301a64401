"""The external height reference of a ship's INS: a depth or height sensor (ROS-free).

What ``ins.height_reference: external`` holds the INS's vertical channel to
(:mod:`rins_ins.wander`, H1-H3): one reading per IMU sample, at the sample's stamp,

    h_ref(t_k) = h(t_k) + n_k,   n_k ~ N(0, sigma^2) white, sigma = ins.height_reference_noise_m

with ``h`` the vehicle's true height above the ellipsoid (``site.height_m`` plus the
heave). The noise comes from its own generator, ``SeedSequence(imu.seed, spawn_key=
(HEIGHT_REFERENCE_STREAM,))``: independent of every IMU noise stream (those are the
children ``0 .. len(STREAMS) - 1`` of the same seed), and drawn in stamp order, so any
chunking of the run gives the same readings. In the batch engine the readings go to
``Navigator.update(..., height_ref_m=...)``; in the ROS graph they are the topic
``rins_common.topics.HEIGHT_REFERENCE``.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: Spawn key of the height reference's generator under ``imu.seed`` (never renumber: the
#: same seed must keep giving the same run; far above the IMU's own children).
HEIGHT_REFERENCE_STREAM = 1000


class HeightReference:
    """Noisy readings of the true height, one per sample, drawn in stamp order.

    Parameters
    ----------
    noise_m : float
        1-sigma of the white reading noise [m] (``ins.height_reference_noise_m``).
    seed : int
        ``imu.seed``.
    """

    def __init__(self, noise_m: float, seed: int):
        self.noise_m = float(noise_m)
        ss = np.random.SeedSequence(int(seed), spawn_key=(HEIGHT_REFERENCE_STREAM,))
        self._rng = np.random.Generator(np.random.PCG64(ss))

    def measure(self, height_m: ArrayLike) -> NDArray:
        """Readings ``(N,)`` [m] of the true heights ``height_m`` (N,) at the next N
        sample stamps (consecutive calls continue the noise stream)."""
        h = np.asarray(height_m, dtype=float).reshape(-1)
        if self.noise_m == 0.0:
            return h.copy()
        return h + self.noise_m * self._rng.standard_normal(len(h))


__all__ = ["HeightReference", "HEIGHT_REFERENCE_STREAM"]
