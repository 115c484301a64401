"""The INS covariance at the end of a gyrocompass alignment, for the covariance tracker
(ROS-free): what the emulated INS (``rins_tools.emulated_ins``) and the batch engine's bag
(``rins_tools.batch_bag``) seed :class:`rins_analytic.covariance.CovarianceTracker` with."""
from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from rins_common.rotation import quat_mul
from rins_common.site import Site
from rins_ins.alignment import predicted_covariance
from rins_ins.config import InsConfig
from rins_kinematics.vehicle import Vehicle
from rins_turntable.config import TurntableConfig


def alignment_seed(site: Site, turntable: TurntableConfig, config: InsConfig,
                   rate_hz: float, vehicle: Vehicle | None = None) -> NDArray:
    """The INS error-state covariance (9, 9) at the end of a gyrocompass alignment, in the
    analytic model's states (:data:`rins_analytic.dynamics.STATE_NAMES`).

    The fine-alignment filter's covariance does not depend on the measurements, so it is
    :func:`rins_ins.alignment.predicted_covariance` on the schedule's block attitudes at
    the site, or of the moored ``vehicle`` in its sea state (``rot_n_vehicle(t)
    rot_vehicle_imu(t)``); its attitude and horizontal velocity
    block becomes ``(phi, dv_E, dv_N)``, with ``phi = -psi`` (eq. (2) of
    rins_analytic.dynamics against psi of rins_ins.alignment). The tracker starts from it
    at t = 0 rather than at the alignment's end: over long runs the 10 min shift is
    immaterial, and it overstates the growth by at most that much.
    """
    schedule = turntable.schedule()

    def rot_n_imu(t_ns: NDArray) -> NDArray:
        q_nv = np.asarray(site.rot_n_vehicle, dtype=float) if vehicle is None \
            else vehicle.state(t_ns).rot_n_vehicle
        return quat_mul(q_nv, schedule.rot_vehicle_imu(t_ns))

    P = predicted_covariance(site, config, rot_n_imu, rate_hz)
    sign = np.array([-1.0, -1.0, -1.0, 1.0, 1.0])
    P0 = np.zeros((9, 9))
    idx = [0, 1, 2, 3, 4]                          # phi_e, phi_n, phi_u, dv_e, dv_n
    P0[np.ix_(idx, idx)] = P[:5, :5] * np.outer(sign, sign)
    return P0


def scenario_tracker(scenario):
    """The INS's fix-covariance tracker for a validated scenario, seeded with the alignment
    with ``ins.alignment: gyrocompass``: what the batch engine's bag publishes and what
    :func:`rins_tools.emulated_ins.covariance_model` builds from the latched scenario."""
    from rins_analytic.covariance import CovarianceTracker
    # on a moving vehicle the moving-base dynamics, published at the last grid step
    tracker = CovarianceTracker.from_scenario(scenario, moving_base=True)
    if scenario.ins.gyrocompass:
        vehicle = Vehicle(scenario.vehicle, scenario.site) if scenario.vehicle.moving else None
        tracker.seed(alignment_seed(scenario.site, scenario.turntable, scenario.ins,
                                    scenario.imu.rate_hz, vehicle))
    return tracker


__all__ = ["alignment_seed", "scenario_tracker"]
