"""Coloured noise in the IMU block frame (rins_analytic.block_noise) against an independent
brute-force propagation: the continuous-time error model augmented with the block-frame
process, ``z' = [[F, G C(t)], [0, -1/tau]] z + w``, discretised by Van Loan's method on
every 0.5 s sub-interval with ``C`` at its middle, the full covariance stepped in a plain
loop. The tracker instead draws the process per IMU sample (0.1 s here) as the simulator
does and sums it per 1 s grid step, so the two share only the error equations.

Their differences, bounded: the discrete Gauss-Markov at 0.1 s against the continuous
one, O(dt / tau) = 3e-5; ``C`` held over 0.5 s inside the 12 deg/s turns,
O((w dt)^2 / 24) = 1.4e-3 of the turns' share; the grid step's mean-input form,
O(|F| h / 12) = 1e-4. Asserted to 1 % of the 1-sigma (2 % of the variance).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.spatial.transform
from numpy.testing import assert_allclose

import rins_analytic as an
from rins_analytic.block_noise import block_attitudes, period_steps, step_terms
from rins_common.site import Site
from rins_common.units import DEG_H, DEG_H_RTH, NS
from rins_imu_sim.config import GyroConfig, ImuConfig
from rins_kinematics.schedule import none, yuan16

SITE = Site(latitude_deg=36.0, longitude_deg=127.0)
HOURS = (1, 6, 24)
#: rot_n_vehicle of the moored vehicle, as a DCM (scipy: quaternions scalar last, as rins)
SITE_C = scipy.spatial.transform.Rotation.from_quat(SITE.rot_n_vehicle).as_matrix()


def _brute_force(schedule, Fa, Ga, f_b, q_b, var0, hours, dt=0.5):
    """1-sigma (E, N) [m] at ``hours`` of a block-frame gyro process (f_b = -1/tau or 0,
    spectral density q_b, initial variance var0), independent of the tracker."""
    na = Fa.shape[0]
    n = na + 3
    cyc = schedule.cycle_ns / NS
    nper = int(round(cyc / dt)) if cyc else 1
    cache = {}
    Qc = np.zeros((n, n))
    Qc[na:, na:] = q_b * np.eye(3)
    P = np.zeros((n, n))
    P[na:, na:] = var0 * np.eye(3)
    T = an.enu_from_position_states(SITE)[:2, an.active_states("hold")]
    out = {}
    steps = {int(round(h * 3600 / dt)): h for h in hours}
    for k in range(max(steps)):
        key = k % nper
        if key not in cache:
            tm = int(round((key + 0.5) * dt * NS))
            q = schedule.rot_vehicle_imu(np.array([tm]))[0]
            C = SITE_C @ scipy.spatial.transform.Rotation.from_quat(q).as_matrix()
            F = np.zeros((n, n))
            F[:na, :na] = Fa
            F[:na, na:] = Ga[:, :3] @ C
            F[na:, na:] = f_b * np.eye(3)
            cache[key] = an.van_loan_noise(F, Qc, dt)
        phi, qd = cache[key]
        P = phi @ P @ phi.T + qd
        if k + 1 in steps:
            cov = T @ P[:na, :na] @ T.T
            out[steps[k + 1]] = np.sqrt(np.diag(cov))
    return out


def _tracker(schedule, gyro: GyroConfig, hours):
    imu = ImuConfig(rate_hz=10.0, gyro=gyro)
    tr = an.CovarianceTracker(schedule, SITE, imu)
    assert tr.covariance_type == an.COVARIANCE_TYPE_DIAGONAL_KNOWN and not tr.approximations
    cov = tr.position_covariances_enu(np.array([int(h * 3600) * NS for h in hours]))
    return {h: np.sqrt(np.diag(c)[:2]) for h, c in zip(hours, cov)}


@pytest.fixture(scope="module")
def model():
    m = an.LinearErrorModel(SITE, 1.0)
    return m.F_active, m.G_active


# the issue's figures (same linear model, body-frame processes rotated by C(t)), 24 h E/N
@pytest.mark.parametrize("name, gyro, f_b, q_b, var0, issue_24h", [
    ("gauss-markov", GyroConfig(bias_instability_deg_h=0.0005, bias_instability_tau_s=3600.0),
     -1.0 / 3600.0, 2 * (0.0005 * DEG_H) ** 2 / 3600.0, (0.0005 * DEG_H) ** 2, 3.9),
    ("rate-random-walk", GyroConfig(rrw_deg_h_rth=5e-5), 0.0, (5e-5 * DEG_H_RTH) ** 2, 0.0,
     0.27),
])
def test_block_frame_process_under_yuan16_matches_brute_force(model, name, gyro, f_b, q_b,
                                                              var0, issue_24h):
    sched = yuan16()
    ref = _brute_force(sched, *model, f_b, q_b, var0, HOURS)
    got = _tracker(sched, gyro, HOURS)
    for h in HOURS:
        assert_allclose(got[h], ref[h], rtol=0.01, err_msg=f"{name} at {h} h")
    # the issue's 1-sigma E/N at 24 h, "about" that figure (E and N differ by ~10 %)
    assert_allclose(got[24], issue_24h, rtol=0.12)


def test_block_frame_process_with_the_gimbal_held_matches_brute_force(model):
    gyro = GyroConfig(bias_instability_deg_h=0.0005, bias_instability_tau_s=3600.0)
    ref = _brute_force(none(), *model, -1 / 3600.0, 2 * (0.0005 * DEG_H) ** 2 / 3600.0,
                       (0.0005 * DEG_H) ** 2, (1, 6))
    got = _tracker(none(), gyro, (1, 6))
    for h in (1, 6):
        assert_allclose(got[h], ref[h], rtol=0.01)
    # rotation removes most of the power: yuan16 is two orders of magnitude below
    assert _tracker(yuan16(), gyro, (6,))[6].max() < 0.05 * got[6].min()


def test_step_terms_against_the_sample_recursion():
    """A, W_uu, W_ub, w_bb of one step against the covariance of the explicit sums
    (a linear map of the 3 (m + 1) standard normals, formed column by column)."""
    m, phi, q, dt = 7, 0.9, 0.3, 0.1
    C = scipy.spatial.transform.Rotation.random(m, random_state=4).as_matrix()
    A, Wuu, Wub, wbb = step_terms(C[None], phi, q, dt)
    # u and b_m as linear maps of (b_0, n_1..n_m)
    M_u = np.zeros((3, 3 * (m + 1)))
    b = np.zeros((3, 3 * (m + 1)))
    b[:, :3] = np.eye(3)
    for k in range(m):
        b1 = phi * b
        b1[:, 3 * (k + 1):3 * (k + 2)] += q * np.eye(3)
        M_u += C[k] @ (0.5 * (b + b1) * dt)
        b = b1
    M_b = b
    assert_allclose(A[0], M_u[:, :3], rtol=1e-12)
    assert_allclose(Wuu[0], M_u[:, 3:] @ M_u[:, 3:].T, rtol=1e-12)
    assert_allclose(Wub[0], M_u[:, 3:] @ M_b[:, 3:].T, rtol=1e-12)
    assert_allclose(wbb[0] * np.eye(3), M_b[:, 3:] @ M_b[:, 3:].T, rtol=1e-12, atol=1e-15)


def test_attitude_tables_repeat_with_the_cycle():
    sched = yuan16()
    assert period_steps(sched, 10.0, 10) == 720
    assert period_steps(none(), 10.0, 10) == 1
    assert period_steps(sched, 10.0, 7) is None          # 7200 samples: not whole steps
    a = block_attitudes(sched, SITE, 10.0, 0, 50)
    b = block_attitudes(sched, SITE, 10.0, 7200, 7250)
    assert_allclose(a, b, rtol=0, atol=1e-12)


def test_non_periodic_grid_gives_the_same_covariance():
    """A grid step that does not divide the cycle takes the sequential path (attitudes per
    chunk, no table): the same covariance as the periodic path at common times."""
    gyro = GyroConfig(bias_instability_deg_h=0.001, rrw_deg_h_rth=1e-4)
    imu = ImuConfig(rate_hz=10.0, gyro=gyro)
    a = an.CovarianceTracker(yuan16(), SITE, imu, step_s=1.0)
    b = an.CovarianceTracker(yuan16(), SITE, imu, step_s=0.7)
    assert a._period == 720 and b._period is None
    t = np.array([7 * 600, 7 * 1200]) * NS
    assert_allclose(b.position_covariances_enu(t), a.position_covariances_enu(t), rtol=2e-3)


def test_online_off_grid_and_bulk_agree():
    gyro = GyroConfig(bias_instability_deg_h=0.001, rrw_deg_h_rth=1e-4)
    imu = ImuConfig(rate_hz=10.0, gyro=gyro)
    t = np.array([100.0, 250.3, 251.0, 251.0, 900.0, 1000.7]) * NS
    t = t.astype(np.int64)
    bulk = an.CovarianceTracker(yuan16(), SITE, imu).position_covariances_enu(t)
    online = an.CovarianceTracker(yuan16(), SITE, imu)
    for k, tk in enumerate(t):
        assert_allclose(online.position_covariance_enu(int(tk)), bulk[k], rtol=1e-9)
    # off grid: between its neighbours' grid steps
    assert bulk[0, 1, 1] < bulk[1, 1, 1] < bulk[2, 1, 1] + 1e-30
    assert math.isfinite(bulk[-1, 0, 0])
