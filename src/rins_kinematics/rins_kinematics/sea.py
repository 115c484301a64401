"""Seeded random sea: the vehicle's motion as a sum of many sinusoids of a spectrum (ROS-free).

``vehicle.random_sea: true`` replaces each axis's three sinusoids (roll, pitch, yaw, heave;
:mod:`rins_kinematics.vehicle`) by ``N = vehicle.sea_components`` sinusoids whose
amplitudes follow a response spectrum and whose phases (and frequency jitter) are drawn
from ``vehicle.sea_seed``: the motion stays a finite sum of sinusoids, analytic and exactly
differentiable, so the truth stays exact (the same code path), and the same seed gives the
same sea.

Spectrum
--------
Waves: the ITTC two-parameter (Bretschneider / Pierson-Moskowitz) spectrum of the
elevation, with significant height ``Hs`` and peak period ``Tp`` of the named sea state
(:data:`WAVE_SPECTRA`)::

    S_w(w) = 5/16 Hs^2 wp^4 / w^5 exp(-5/4 (wp / w)^4)       [m^2 s],  wp = 2 pi / Tp

Response of the ship, per axis, a damped resonance at the axis's natural period ``Tn``
(the sea state's first period: roll 10 s, pitch 7 s, yaw 12 s, heave 8 s) with damping
ratio ``zeta`` (:data:`RESPONSE`)::

    |H(w)|^2 = 1 / ((1 - (w / wn)^2)^2 + (2 zeta w / wn)^2),   wn = 2 pi / Tn
    S_heave = |H|^2 S_w,   S_angle = |H|^2 (w^2 / g)^2 S_w     (wave slope, deep water)

Each axis's spectrum is scaled so that its variance equals that of the named sea state's
three sinusoids (``sum A_k^2 / 2``, including any ``*_amplitude_*`` override): the random
sea has the sea state's RMS motion with a continuous spectrum. Realisation: ``N`` bands of
equal width over :data:`BAND_RAD_S`, one sinusoid per band at a uniformly jittered
frequency with amplitude ``sqrt(2 S(w_i) dw)`` and a uniform random phase.
"""
from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from rins_common.earth import GAMMA_E

#: Significant wave height [m] and peak period [s] per named sea state (WMO 3, 4, 5:
#: mid-range heights; the fully developed peak periods of those heights).
WAVE_SPECTRA: dict[str, tuple[float, float]] = {
    "none": (0.0, 8.0), "slight": (0.88, 7.5), "moderate": (1.88, 8.8), "rough": (3.25, 9.7)}
#: Natural period [s] and damping ratio of the response per axis (roll, pitch, yaw, heave).
RESPONSE: tuple[tuple[float, float], ...] = ((10.0, 0.1), (7.0, 0.3), (12.0, 0.5), (8.0, 0.3))
#: Frequency band of the realisation [rad/s] (periods 31 s to 3.1 s).
BAND_RAD_S: tuple[float, float] = (0.2, 2.0)


def ittc_spectrum(w: NDArray, hs_m: float, tp_s: float) -> NDArray:
    """ITTC two-parameter wave elevation spectrum [m^2 s] at ``w`` [rad/s] (module doc)."""
    wp = 2.0 * math.pi / tp_s
    w = np.asarray(w, dtype=float)
    return 5.0 / 16.0 * hs_m ** 2 * wp ** 4 / w ** 5 * np.exp(-1.25 * (wp / w) ** 4)


def response_spectrum(w: NDArray, axis: int, sea_state: str) -> NDArray:
    """Unscaled response spectrum of ``axis`` (0..3: roll, pitch, yaw, heave) at ``w``."""
    _, tp = WAVE_SPECTRA[sea_state]          # the shape only: the variance is set later
    tn, zeta = RESPONSE[axis]
    r = np.asarray(w, dtype=float) / (2.0 * math.pi / tn)
    h2 = 1.0 / ((1.0 - r * r) ** 2 + (2.0 * zeta * r) ** 2)
    s = h2 * ittc_spectrum(w, 1.0, tp)
    return s if axis == 3 else s * (np.asarray(w) ** 2 / GAMMA_E) ** 2


def random_components(sea_state: str, amplitude: NDArray, seed: int, n: int
                      ) -> tuple[NDArray, NDArray, NDArray]:
    """Amplitudes, periods [s] and phases [rad] (4, n) of a seeded random sea.

    Parameters
    ----------
    sea_state : str
        Named sea state (the spectrum's shape).
    amplitude : (4, K) ndarray
        The deterministic sinusoids' amplitudes (rad, rad, rad, m): each axis's variance
        ``sum A^2 / 2`` is kept.
    seed : int
        ``vehicle.sea_seed``.
    n : int
        Sinusoids per axis.
    """
    rng = np.random.default_rng([int(seed), 13])
    lo, hi = BAND_RAD_S
    dw = (hi - lo) / n
    amp, per, pha = np.zeros((4, n)), np.zeros((4, n)), np.zeros((4, n))
    for axis in range(4):
        w = lo + (np.arange(n) + rng.uniform(0.0, 1.0, n)) * dw
        s = response_spectrum(w, axis, sea_state)
        a = np.sqrt(2.0 * s * dw)
        var = 0.5 * float(np.sum(np.asarray(amplitude[axis]) ** 2))
        amp[axis] = a * math.sqrt(var / (0.5 * float(np.sum(a * a)))) if var > 0 else 0.0
        per[axis] = 2.0 * math.pi / w
        pha[axis] = rng.uniform(-math.pi, math.pi, n)
    return amp, per, pha


__all__ = ["WAVE_SPECTRA", "RESPONSE", "BAND_RAD_S", "ittc_spectrum", "response_spectrum",
           "random_components"]
