"""The INS covariance at the end of a gyrocompass alignment, for the covariance tracker
(ROS-free): what the emulated INS (``rins_tools.emulated_ins``), the batch engine's bag
(``rins_tools.batch_bag``) and the studies seed
:class:`rins_analytic.covariance.CovarianceTracker` with.

The alignment filter runs with its own priors and noise (``ins.alignment_*``: what an INS
knows of its sensors, the whole error, whether it is the same in every unit or not); the
covariance the INS publishes is of the error across units, from the scenario's 1-sigma
values and noise (``imu.*_sigma_*``, ARW, VRW), as everywhere else in the tracker. So the
filter's own covariance (:func:`rins_ins.alignment.predicted_covariance`) is not the seed:
it takes the deterministic part as random too, and it is blind to the attitude error's
correlation with the constants (the tilt an accelerometer bias left, the heading the east
gyro's left), which go on driving the navigation and cancel against it. The seed is the
covariance analysis of the filter's actual error (:func:`rins_ins.alignment.
actual_covariance`: the filter's gains, the scenario's statistics) on the block attitudes
of the schedule at the site, or of the moored ship in its sea state; split into its part
driven by the tracker's constants (the sensitivities at the start), its covariance with
the tracker's Gauss-Markov states, and the rest. The true error at the coarse end is taken
with the filter's prior for the attitude (the fine alignment forgets it: a test), zero
velocity error, the scenario's constants and Gauss-Markov biases (constant over the
alignment: their decay over 10 min of a 1 h correlation time is neglected; a rate random
walk starts at zero and is left out). The filter feeds its estimates back, so the
strapdown is left with minus the estimation error ``e`` (``psi = -e_psi``), and the
analytic model's ``phi = -psi`` (eq. (2) of rins_analytic.dynamics against psi of
rins_ins.alignment). The tracker starts from it at the alignment's end
(:func:`navigation_start_ns`; ``CovarianceTracker.seed``): started at t = 0 instead, the
alignment's tilt would run 10 min of Schuler phase ahead.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from rins_common.config import MISALIGNMENT_INDEX
from rins_common.rotation import quat_mul
from rins_common.site import Site
from rins_common.timing import sample_index, stamp_ns
from rins_common.units import ARCSEC, DEG_H, PPM, UG
from rins_imu_sim.config import ImuConfig
from rins_imu_sim.model import CONSTANT_TERMS, ImuModel
from rins_ins.alignment import (
    I_BA,
    I_BG,
    I_DV,
    I_PSI,
    I_SA,
    I_SG,
    N_STATES,
    FilterModel,
    actual_covariance,
    phase_times_ns,
)
from rins_ins.config import InsConfig
from rins_kinematics.vehicle import Vehicle
from rins_turntable.config import TurntableConfig

#: The filter's state index and SI unit of the tracker's unit constants, by section and key
#: (``rins_analytic.covariance`` labels ``imu.<sec>.<key>[axis]`` / ``imu.<sec>.<key>.<ij>``).
_CONSTANT_STATES = {("gyro", "bias_deg_h"): (I_BG, DEG_H), ("accel", "bias_ug"): (I_BA, UG),
                    ("gyro", "scale_factor_ppm"): (I_SG, PPM),
                    ("accel", "scale_factor_ppm"): (I_SA, PPM),
                    ("gyro", "misalignment_arcsec"): (I_SG, ARCSEC),
                    ("accel", "misalignment_arcsec"): (I_SA, ARCSEC)}


def _parse(label: str) -> tuple[str, str, int, int]:
    """``(section, key, row, column)`` of a tracker constant's label (``imu.gyro.bias_deg_h[x]``:
    the diagonal; ``imu.gyro.misalignment_arcsec.xz``: the misalignment's entry)."""
    sec, rest = label.split(".")[1], label.split(".", 2)[2]
    if rest.endswith("]"):
        axis = "xyz".index(rest[-2])
        return sec, rest[:-3], axis, axis
    key, ij = rest.rsplit(".", 1)
    return (sec, key) + MISALIGNMENT_INDEX[ij]


def constant_state(label: str) -> tuple[int, float]:
    """The fine-alignment filter's state index and the SI value of one key unit of the
    covariance tracker's constant ``label`` (e.g. ``imu.gyro.misalignment_arcsec.xz``)."""
    sec, key, row, col = _parse(label)
    states, unit = _CONSTANT_STATES[(sec, key)]
    if states in (I_BG, I_BA):
        return states.start + row, unit
    return states.start + 3 * row + col, unit


def alignment_seed(site: Site, turntable: TurntableConfig, config: InsConfig,
                   imu: ImuConfig, vehicle: Vehicle | None = None,
                   constants: tuple[str, ...] = (), coloured: tuple = ()
                   ) -> tuple[NDArray, NDArray, NDArray]:
    """The INS's error at the end of a gyrocompass alignment for the covariance tracker
    (module doc): ``(P0, S0, X0)``.

    ``S0`` (9, nc) is the regression of the attitude and horizontal velocity error on the
    tracker's random constants (``cov(x, c) diag(sigma^2)^-1``: the tracker's ``x = S c``
    at the start); ``X0`` (9, 3 n) the error's covariance with its Gauss-Markov bias
    states (block axes, zero columns for a random walk); ``P0`` (9, 9) the covariance of
    the rest (the Gauss-Markov states' share included: ``X0`` is its block with them). In
    the analytic model's states (:data:`rins_analytic.dynamics.STATE_NAMES`).

    Parameters
    ----------
    site, turntable, config, imu
        The scenario's sections (``config`` the INS's: its filter).
    vehicle : Vehicle, optional
        The moored ship in its sea state (None: the site's static vehicle).
    constants : tuple of str
        The tracker's constant labels (``CovarianceTracker.constants``), in its order.
    coloured : tuple of rins_analytic.block_noise.ColouredTerm
        The tracker's coloured terms (``CovarianceTracker.coloured``), in its order.
    """
    schedule = turntable.schedule()

    def rot_n_imu(t_ns: NDArray) -> NDArray:
        q_nv = np.asarray(site.rot_n_vehicle, dtype=float) if vehicle is None \
            else vehicle.state(t_ns).rot_n_vehicle
        return quat_mul(q_nv, schedule.rot_vehicle_imu(t_ns))

    sigma_key = np.array([_sigma_of(imu, label) for label in constants])
    P0t, M0, var = _true_start(config, constants, sigma_key, coloured)
    arw2, vrw2 = ImuModel(imu).white_noise_psd()
    Qc = np.zeros((N_STATES, N_STATES))
    Qc[I_PSI, I_PSI] = arw2 * np.eye(3)
    Qc[I_DV, I_DV] = vrw2 * np.eye(2)
    Pe, M = actual_covariance(site, config, rot_n_imu, imu.rate_hz, P0t, Qc, M0)
    return _tracker_seed(Pe, M, sigma_key, var)


def _true_start(config: InsConfig, constants: tuple[str, ...], sigma_key: NDArray,
                coloured: tuple) -> tuple[NDArray, NDArray, NDArray]:
    """The true error's covariance at the coarse end (29, 29), its covariance with the
    constants and the Gauss-Markov states (29, nc + 3 n), and those states' variances."""
    nc = len(constants)
    P0t = np.zeros((N_STATES, N_STATES))
    P0t[I_PSI, I_PSI] = FilterModel.from_config(config).prior()[I_PSI, I_PSI]
    M0 = np.zeros((N_STATES, nc + 3 * len(coloured)))
    for col, (label, sig) in enumerate(zip(constants, sigma_key)):
        i, unit = constant_state(label)
        P0t[i, i] += (unit * sig) ** 2
        M0[i, col] = -unit * sig ** 2             # cov(e0, c) = -cov(x_c, c), c in key units
    var = np.zeros(3 * len(coloured))
    for k, term in enumerate(coloured):
        if term.phi >= 1.0:                       # a random walk: zero at the start
            continue
        rows = I_BG if term.cols.start == 0 else I_BA
        for axis in range(3):
            i, col = rows.start + axis, nc + 3 * k + axis
            P0t[i, i] += term.var0
            M0[i, col] = -term.var0
            var[3 * k + axis] = term.var0
    return P0t, M0, var


def _tracker_seed(Pe: NDArray, M: NDArray, sigma_key: NDArray, var: NDArray
                  ) -> tuple[NDArray, NDArray, NDArray]:
    """``(P0, S0, X0)`` of :func:`alignment_seed` from the filter's actual error covariance
    ``Pe`` and its covariance ``M`` with the constants and Gauss-Markov states (``var``:
    their variances, unused but for their count)."""
    nc = len(sigma_key)
    # the filter feeds its estimates back: the strapdown is left with minus the estimation
    # error, psi = -e_psi, dv = -e_dv; and phi = -psi
    sign = np.array([1.0, 1.0, 1.0, -1.0, -1.0])
    idx = [0, 1, 2, 3, 4]                          # phi_e, phi_n, phi_u, dv_e, dv_n
    S0 = np.zeros((9, nc))
    if nc:
        S0[idx] = M[:5, :nc] * sign[:, None] / sigma_key[None, :] ** 2
    X0 = np.zeros((9, len(var)))
    X0[idx] = M[:5, nc:] * sign[:, None]
    # the tracker's state is S c plus a part of covariance P that holds the Gauss-Markov
    # states too: only the constants' share leaves P (X0 is a block of P, not of S)
    explained = (S0[idx] * sigma_key ** 2) @ S0[idx].T
    P0 = np.zeros((9, 9))
    P0[np.ix_(idx, idx)] = Pe[:5, :5] * np.outer(sign, sign) - explained
    return 0.5 * (P0 + P0.T), S0, X0


def _sigma_of(imu: ImuConfig, label: str) -> float:
    """The scenario's 1-sigma [key unit] of the tracker's constant ``label``."""
    sec, key = _parse(label)[:2]
    for sec_, key_, sigma_key, _ in CONSTANT_TERMS:
        if (sec_, key_) == (sec, key):
            return float(getattr(getattr(imu, sec), sigma_key))
    raise ValueError(f"unknown constant {label!r}")


def navigation_start_ns(config: InsConfig, rate_hz: float) -> int:
    """When the INS starts navigating after a gyrocompass alignment [ns]: the first IMU
    stamp at or after the alignment's nominal end (:func:`rins_ins.alignment.phase_times_ns`,
    as :class:`rins_ins.alignment.Aligner` ends)."""
    t_end = phase_times_ns(config)[1]
    return stamp_ns(rate_hz, sample_index(rate_hz, t_end - 1) + 1)


def scenario_tracker(scenario):
    """The INS's fix-covariance tracker for a validated scenario, seeded with the alignment
    with ``ins.alignment: gyrocompass``: what the batch engine's bag publishes and what
    :func:`rins_tools.emulated_ins.covariance_model` builds from the latched scenario."""
    from rins_analytic.covariance import CovarianceTracker
    # on a moving vehicle the moving-base dynamics, published at the last grid step
    tracker = CovarianceTracker.from_scenario(scenario, moving_base=True)
    if scenario.ins.gyrocompass:
        vehicle = Vehicle(scenario.vehicle, scenario.site) if scenario.vehicle.moving else None
        P0, S0, X0 = alignment_seed(scenario.site, scenario.turntable, scenario.ins,
                                    scenario.imu, vehicle, tuple(tracker.constants),
                                    tuple(tracker.coloured))
        tracker.seed(P0, navigation_start_ns(scenario.ins, scenario.imu.rate_hz), S0, X0)
    return tracker


__all__ = ["alignment_seed", "constant_state", "navigation_start_ns", "scenario_tracker"]
