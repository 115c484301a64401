"""Strapdown core: algorithm checks against independent analytic results (ROS-free)."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from scipy.integrate import quad

from rins_common import earth
from rins_common.rotation import quat_conj, quat_from_rotvec, quat_mul, quat_to_rotvec
from rins_common.site import Site
from rins_common.timing import sample_times_ns
from rins_common.units import ARCSEC, DEG_H, HOUR
from rins_ins.config import InsConfig
from rins_ins.strapdown import NavState, Strapdown, initial_state, output_times_ns
from rins_kinematics.schedule import none, yuan16
from rins_kinematics.truth import Truth

SITE = Site(36.0, 127.0, 0.0)
RATE_HZ = 100.0


def run(schedule, hours, cfg=None, gyro_bias_x=0.0, chunk=200_000, site=SITE,
        rate_hz=RATE_HZ):
    """Navigate the block of ``schedule`` for ``hours``; outputs concatenated."""
    cfg = InsConfig() if cfg is None else cfg
    truth = Truth(schedule, site)
    sd = Strapdown(initial_state(site, cfg), cfg, height_ref_m=site.height_m)
    n = int(round(hours * HOUR * rate_hz))
    outs = []
    for k0 in range(0, n, chunk):
        t = sample_times_ns(rate_hz, k0, min(n, k0 + chunk) + 1)
        dth, dv = truth.increments(t)
        # an x-gyro bias added to the truth increments: an independent check of the
        # IMU error model's bias term (which adds b dt the same way)
        dth[:, 0] += gyro_bias_x * np.diff(t) * 1e-9
        outs.append(sd.update(t, dth, dv))
    cat = {f: np.concatenate([getattr(o, f) for o in outs])
           for f in ("t_ns", "lat_rad", "lon_rad", "height_m", "vel_n", "rot_n_b")}
    north, east, _ = earth.position_error_m(cat["lat_rad"], cat["lon_rad"], cat["height_m"],
                                            site.lat_rad, site.lon_rad, site.height_m)
    cat["north_m"], cat["east_m"] = north, east
    return cat


def test_scalar_earth_forms_match_the_vectorised_ones():
    for lat, h in [(0.0, 0.0), (0.6283, 12.5), (-1.2, 3000.0), (1.5, -40.0)]:
        rm, rn = earth.principal_radii_s(lat, h)
        assert_allclose([rm, rn], earth.principal_radii(lat, h), rtol=1e-15)
        assert_allclose(earth.normal_gravity_s(lat, h), earth.normal_gravity(lat, h), rtol=1e-15)


def test_stationary_block_stays_put():
    # gimbal held at zero: the exact increments are Earth rate and -gravity in the
    # block; the n-frame and body rotations cancel, so only rounding remains
    # (float64 latitude resolution 1e-16 rad = 1 nm; 720 000 samples)
    r = run(none(), 2.0)
    assert np.max(np.hypot(r["north_m"], r["east_m"])) < 1e-6
    assert np.max(np.abs(r["vel_n"])) < 1e-9
    assert_allclose(r["height_m"], SITE.height_m, atol=0)


def test_ideal_rotating_block_floor_2h():
    # ideal (yuan16, no error): the 24 h bench gives < 0.4 mm against the 0.05 m
    # requirement; the error is Schuler-bounded, so a linear share of the 24 h
    # budget (0.05 m * 2 / 24 = 4.2 mm) is a safe, still tight CI bound for 2 h.
    r = run(yuan16(), 2.0)
    assert np.max(np.hypot(r["north_m"], r["east_m"])) < 0.05 * 2.0 / 24.0
    # and the block attitude follows the gimbal (truth rot_n_imu) to a few nrad
    q_true = quat_mul(SITE.rot_n_vehicle, yuan16().rot_vehicle_imu(r["t_ns"]))
    err = quat_to_rotvec(quat_mul(r["rot_n_b"], quat_conj(q_true)))
    assert np.max(np.abs(err)) < 1e-8


def test_x_gyro_bias_matches_the_classical_closed_form():
    # paper-fig2-fixed (no rotation, x = E gyro bias 0.01 deg/h): eq. 16 of Kim et al.
    # dL = -eps_E (sin(W t)/W - sin(ws t) cos(W sinL t)/ws) [rad of latitude]. The
    # closed form neglects terms of relative order W/ws (6 %) on its Schuler part,
    # which is itself W/ws of the peak, so 1 % of the running peak is a fair bound
    # (the 24 h bench measures 0.4 %).
    eps = 0.01 * DEG_H
    r = run(none(), 4.0, gyro_bias_x=eps)
    t = r["t_ns"] * 1e-9
    lat = SITE.lat_rad
    w_ie = earth.OMEGA_IE
    w_s = 2.0 * np.pi / earth.schuler_period_s(lat, SITE.height_m)
    d_lat = -eps * (np.sin(w_ie * t) / w_ie
                    - np.sin(w_s * t) * np.cos(w_ie * np.sin(lat) * t) / w_s)
    d_lat_sim = r["lat_rad"] - lat
    peak = np.max(np.abs(d_lat))
    assert np.max(np.abs(d_lat_sim - d_lat)) < 0.01 * peak
    # sign: a positive east-gyro bias drives latitude south here
    assert d_lat_sim[-1] < 0 and d_lat[-1] < 0


def test_chunking_does_not_change_the_result():
    # the kernel carries all state (incl. the previous increments of coning and
    # sculling), so any split gives bit-identical numbers (brief: 1e-12)
    sch = yuan16()
    truth = Truth(sch, SITE)
    cfg = InsConfig(output_rate_hz=7.0)      # stamps inside sample intervals too
    n = 20_000
    t = sample_times_ns(RATE_HZ, 0, n + 1)
    dth, dv = truth.increments(t)
    dth[:, 0] += 1e-7 * np.sin(np.arange(n))     # non-trivial coning/sculling history
    whole = Strapdown(initial_state(SITE, cfg), cfg).update(t, dth, dv)
    sd = Strapdown(initial_state(SITE, cfg), cfg)
    parts = []
    rng = np.random.default_rng(3)
    cuts = np.sort(rng.choice(np.arange(1, n), 40, replace=False))
    for a, b in zip(np.r_[0, cuts], np.r_[cuts, n]):
        parts.append(sd.update(t[a:b + 1], dth[a:b], dv[a:b]))
    for f in ("t_ns", "lat_rad", "lon_rad", "height_m", "vel_n", "rot_n_b"):
        assert_array_equal(np.concatenate([getattr(p, f) for p in parts]), getattr(whole, f))
    assert len(whole) == len(output_times_ns(7.0, 0, int(t[-1])))


_REF_SCRIPT = r"""
import json, sys, numpy as np
from rins_common.site import Site
from rins_common.timing import sample_times_ns
from rins_kinematics.truth import Truth
from rins_ins.config import InsConfig
from rins_ins.strapdown import Strapdown, initial_state
from rins_kinematics.schedule import yuan16
site = Site(36.0, 127.0, 0.0)
cfg = InsConfig(output_rate_hz=100.0, vertical=sys.argv[1])
# 1000 s .. 1006 s at 100 Hz: the end of a stop and the start of a turn
t = sample_times_ns(100.0, 100_000 - 300, 100_000 + 301)
dth, dv = Truth(yuan16(), site).increments(t)
dth[:, 1] += 3e-9
st = initial_state(site, cfg)
from dataclasses import replace
sd = Strapdown(replace(st, t_ns=int(t[0])), cfg)
o = sd.update(t, dth, dv)
print(json.dumps({"lat": o.lat_rad.tolist(), "lon": o.lon_rad.tolist(), "h": o.height_m.tolist(),
                  "vel": o.vel_n.tolist(), "q": o.rot_n_b.tolist()}))
"""


@pytest.mark.parametrize("vertical", ["hold", "free"])
def test_compiled_kernel_matches_the_interpreted_reference(vertical):
    from rins_common.jit import JIT_ENABLED
    if not JIT_ENABLED:
        pytest.skip("numba not available: only the reference runs")
    outs = []
    for no_jit in ("0", "1"):
        env = dict(os.environ, RINS_NO_JIT=no_jit)
        p = subprocess.run([sys.executable, "-c", _REF_SCRIPT, vertical], env=env,
                           capture_output=True, text=True, timeout=240, check=True)
        outs.append(json.loads(p.stdout))
    jit, ref = outs
    # same IEEE operations (fastmath off): agreement to rounding, 1e-12 relative
    for key in ref:
        assert_allclose(np.array(jit[key]), np.array(ref[key]), rtol=1e-12, atol=1e-15)


def _coning_run(h_s: float, n: int):
    """Classical coning (half-angle beta, frequency W) integrated by the kernel."""
    beta, w = 0.01, 2 * np.pi * 5.0

    def q_ib(t):  # q = [0, sin(b/2) cos(Wt), sin(b/2) sin(Wt), cos(b/2)] (scalar last)
        t = np.asarray(t, float)
        return np.stack([np.zeros_like(t), np.sin(beta / 2) * np.cos(w * t),
                         np.sin(beta / 2) * np.sin(w * t), np.full_like(t, np.cos(beta / 2))], -1)

    tt = np.arange(n + 1) * h_s
    a, b = tt[:-1], tt[1:]
    # exact integrals of omega = (-2 W sin^2(b/2), -W sin b sin Wt, W sin b cos Wt)
    dth = np.stack([-2 * w * np.sin(beta / 2) ** 2 * (b - a),
                    np.sin(beta) * (np.cos(w * b) - np.cos(w * a)),
                    np.sin(beta) * (np.sin(w * b) - np.sin(w * a))], -1)
    lat = 0.3
    sd = Strapdown(NavState(0, lat, 0.0, 0.0), InsConfig(output_rate_hz=1.0))
    o = sd.update(np.round(tt * 1e9).astype(np.int64), dth, np.zeros_like(dth))
    t_out = o.t_ns * 1e-9
    # truth: the n frame turns at Earth rate about a fixed axis (the site is fixed)
    q_nn = quat_from_rotvec(-earth.earth_rate_n(lat)[None, :] * t_out[:, None])
    q_true = quat_mul(q_nn, quat_mul(quat_conj(q_ib(0.0))[None, :], q_ib(t_out)))
    err = quat_to_rotvec(quat_mul(quat_conj(q_true), o.rot_n_b))
    return err, t_out, beta, w


def test_coning_correction_has_its_theoretical_residual():
    # the previous-sample algorithm phi = dth_k + dth_{k-1} x dth_k / 12 over-estimates
    # the coning of this motion by sin^2(b) W (W h)^4 / 60 per second (expansion of
    # 4 sin^2(Wh/2) sin(Wh) / 12 against (Wh - sin Wh) / 2); without the term the
    # error would be sin^2(b) W (W h)^2 / 12 per second, 50x more here.
    h = 0.01
    err, t, beta, w = _coning_run(h, 10_000)
    predicted = np.sin(beta) ** 2 * w * (w * h) ** 4 / 60.0 * t[-1]
    # next term of the expansion is (W h)^2 = 10 % smaller; 3 % observed difference
    assert_allclose(np.linalg.norm(err[-1]), predicted, rtol=0.03)
    assert err[-1][0] < 0                                   # along -x: an over-estimate


def _sculling_run(h_s: float, t_end_s: float = 10.0):
    """Sculling at the equator: rocking about North, specific force along the body z."""
    th0, w, acc = 0.01, 2 * np.pi * 5.0, 1.0
    n = int(round(t_end_s / h_s))
    tt = np.arange(n + 1) * h_s
    a, b = tt[:-1], tt[1:]
    dth = np.zeros((n, 3))
    # the rocking axis is North, along Earth rate at the equator: the two commute, so
    # the body angle from ENU is exactly th0 sin(W t)
    dth[:, 1] = th0 * (np.sin(w * b) - np.sin(w * a)) + earth.OMEGA_IE * (b - a)
    dv = np.zeros((n, 3))
    dv[:, 2] = acc * (np.cos(w * a) - np.cos(w * b)) / w
    sd = Strapdown(NavState(0, 0.0, 0.0, 0.0), InsConfig(output_rate_hz=1.0))
    o = sd.update(np.round(tt * 1e9).astype(np.int64), dth, dv)
    # f_E = acc sin(Wt) sin(th0 sin(Wt)): the rectified east velocity, by quadrature
    exact = sum(quad(lambda s: acc * np.sin(w * s) * np.sin(th0 * np.sin(w * s)), i * 0.2,
                     (i + 1) * 0.2, epsabs=1e-15, epsrel=1e-14)[0]
                for i in range(int(round(t_end_s / 0.2))))
    scul = (np.cross(dth[:-1], dv[1:]) + np.cross(dv[:-1], dth[1:])).sum(0)[0] / 12.0
    return o.vel_n[-1, 0] - exact, exact, scul


def test_sculling_compensation_is_fourth_order():
    e1, exact, scul = _sculling_run(0.01)
    e2, _, _ = _sculling_run(0.005)
    # rectified velocity th0 acc T / 2 = 0.05 m/s; the sculling term itself is 8e-4 m/s
    # (what a wrong sign or coefficient would leave); the residual is 2 % of it
    assert abs(exact - 0.05) < 1e-4
    assert abs(e1) < 0.05 * abs(scul)
    # halving the step divides a fourth-order residual by 16 (second order: 4)
    assert 12.0 < e1 / e2 < 20.0


def test_free_vertical_channel_diverges_as_predicted():
    # free-inertial height: d2(dh)/dt2 = l0^2 dh - c^2 (dh - dh0), with l0^2 = -dg/dh from
    # the normal-gravity height term and c = 2 W cos L the Coriolis loop through the
    # east velocity (dvE/dt = -c vU, so vE = -c (dh - dh0)); hence
    # dh = dh0 (l0^2 cosh(l t) - c^2) / l^2 with l^2 = l0^2 - c^2.
    cfg = InsConfig(vertical="free", initial_position_error_m=(0.0, 0.0, 0.01),
                    output_rate_hz=0.1)
    r = run(none(), 0.5, cfg=cfg)
    t = r["t_ns"] * 1e-9
    sin2 = np.sin(SITE.lat_rad) ** 2
    l0_2 = 2.0 * earth.normal_gravity(SITE.lat_rad, 0.0) / earth.A * (
        1.0 + earth.F + earth.M_RATIO - 2.0 * earth.F * sin2)
    c2 = (2.0 * earth.OMEGA_IE * np.cos(SITE.lat_rad)) ** 2
    l2 = l0_2 - c2
    expected = 0.01 * (l0_2 * np.cosh(np.sqrt(l2) * t) - c2) / l2
    # 30 min = 3.2 / l: 12x growth; the Coriolis term alone changes it by 0.7 %
    # observed 3.5e-4 (the discrete-time update and the pendulous h in M + h)
    assert_allclose(r["height_m"] - SITE.height_m, expected, rtol=1e-3)
    assert expected[-1] > 0.1


def test_hold_vertical_keeps_the_site_height():
    site = Site(36.0, 127.0, 250.0)
    cfg = InsConfig(initial_position_error_m=(0.0, 0.0, 40.0),
                    initial_velocity_error_m_s=(0.0, 0.0, 3.0))
    r = run(yuan16(), 0.1, cfg=cfg, site=site)
    assert_array_equal(r["height_m"], 250.0)
    assert_array_equal(r["vel_n"][:, 2], 0.0)


def test_initial_north_velocity_error_is_a_schuler_oscillation():
    # classical result: dN(t) = dv0 sin(ws t) / ws for an initial north velocity error,
    # its plane of oscillation turned by the Foucault rate W sinL (cos(W sinL t) on
    # the north axis). The Earth-rate couplings left out (tilt from latitude error,
    # Coriolis) are of relative order W / ws = 6 % at most; observed 1.1 %.
    dv0 = 0.01
    cfg = InsConfig(initial_velocity_error_m_s=(0.0, dv0, 0.0), output_rate_hz=0.2)
    t_s = earth.schuler_period_s(SITE.lat_rad)
    r = run(none(), t_s / HOUR, cfg=cfg)
    t = r["t_ns"] * 1e-9
    w_s = 2.0 * np.pi / t_s
    expected = dv0 * np.sin(w_s * t) / w_s * np.cos(earth.OMEGA_IE * np.sin(SITE.lat_rad) * t)
    amp = dv0 / w_s
    assert np.max(np.abs(r["north_m"] - expected)) < 0.02 * amp
    assert_allclose(r["vel_n"][0, 1], dv0, rtol=1e-3)


def test_initial_errors_are_applied_with_their_conventions():
    cfg = InsConfig(initial_attitude_error_arcsec=(10.0, -20.0, 30.0),
                    initial_position_error_m=(100.0, -50.0, 7.0), vertical="free",
                    initial_velocity_error_m_s=(0.1, 0.2, 0.3))
    st = initial_state(SITE, cfg)
    north, east, up = earth.position_error_m(st.lat_rad, st.lon_rad, st.height_m,
                                             SITE.lat_rad, SITE.lon_rad, SITE.height_m)
    # float64 resolution of latitude and longitude: 1e-16 rad = 1 nm
    assert_allclose([east, north, up], [100.0, -50.0, 7.0], rtol=0, atol=1e-8)
    psi = quat_to_rotvec(quat_mul(st.rot_n_b, quat_conj(SITE.rot_n_vehicle)))
    assert_allclose(psi / ARCSEC, [10.0, -20.0, 30.0], rtol=1e-9)
    assert_allclose(st.vel_n, [0.1, 0.2, 0.3])
    held = initial_state(SITE, InsConfig(initial_position_error_m=(0, 0, 7.0),
                                         initial_velocity_error_m_s=(0, 0, 0.3)))
    assert held.height_m == SITE.height_m and held.vel_n[2] == 0.0


def test_output_stamps_are_the_truth_stamps():
    t = output_times_ns(3.0, 0, 10 * 10**9)
    assert_array_equal(t, sample_times_ns(3.0, 1, 31))
    assert_array_equal(output_times_ns(3.0, int(t[4]), int(t[9])), t[5:10])
    # a chunk between two output stamps holds none; one ending on a stamp holds it
    assert output_times_ns(3.0, int(t[4]), int(t[5]) - 1).size == 0
    assert_array_equal(output_times_ns(3.0, int(t[5]) - 1, int(t[5])), t[5:6])


def test_update_rejects_a_time_that_is_not_the_state_time():
    sd = Strapdown(NavState(5, 0.6, 2.2, 0.0), InsConfig())
    with pytest.raises(ValueError, match="state time"):
        sd.update(np.array([0, 10]), np.zeros((1, 3)), np.zeros((1, 3)))
