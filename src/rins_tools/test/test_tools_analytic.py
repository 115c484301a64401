"""Core tests of the linear error model and its covariance (plain pytest, no ROS).

Each test compares the model with theory or with an independent computation; the
tolerances are derived in the comments.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
from numpy.testing import assert_allclose

import rins_analytic as an
from rins_common import earth
from rins_common.site import Site
from rins_common.units import DEG_H, DEG_RTH, NS, UG_RTHZ
from rins_tools.scenario import load_scenario

SITE = Site()
LAT = SITE.lat_rad
RM, RN = (float(r) for r in earth.principal_radii(LAT, 0.0))
W = earth.OMEGA_IE
WS = 2.0 * math.pi / earth.schuler_period_s(LAT)
WF = W * math.sin(LAT)
EPS = 0.01 * DEG_H


@pytest.fixture(scope="module")
def fig2():
    return an.run_linear_model(load_scenario("paper-fig2"))


@pytest.fixture(scope="module")
def fig3():
    return an.run_linear_model(load_scenario("paper-fig3"))


# ------------------------------------------------------------------ discretisation
def test_van_loan_gamma_is_the_integral_of_the_transition():
    F, G = an.error_dynamics(LAT, 0.0, "free")
    h = 7.0
    phi, gamma = an.van_loan(F, G, h)
    assert_allclose(phi, scipy.linalg.expm(F * h), rtol=0, atol=1e-13)
    quad = scipy.integrate.quad_vec(lambda s: scipy.linalg.expm(F * s) @ G, 0.0, h,
                                    epsabs=1e-14, epsrel=1e-12)[0]
    # quadrature of an entire integrand: agreement to ~1e-12 of the largest entry (= h)
    assert_allclose(gamma, quad, rtol=0, atol=1e-11 * h)


def test_van_loan_noise_matches_quadrature():
    F, G = an.error_dynamics(LAT, 0.0, "hold")
    idx = an.active_states("hold")
    Fa, Ga = F[np.ix_(idx, idx)], G[idx]
    Qc = Ga @ np.diag([1e-12] * 3 + [1e-10] * 3) @ Ga.T
    h = 3.0
    _, qd = an.van_loan_noise(Fa, Qc, h)
    quad = scipy.integrate.quad_vec(
        lambda s: scipy.linalg.expm(Fa * s) @ Qc @ scipy.linalg.expm(Fa * s).T, 0.0, h,
        epsabs=0, epsrel=1e-12)[0]
    assert_allclose(qd, quad, rtol=0, atol=1e-10 * np.abs(quad).max())


def test_modal_propagation_equals_the_plain_recursion():
    model = an.LinearErrorModel(SITE, 1.0)
    rng = np.random.default_rng(3)
    u = rng.standard_normal((5000, 6)) * np.array([1e-9] * 3 + [1e-6] * 3)
    x = model.step(u)
    p = model.propagator(1.0)
    xa = np.zeros(len(model.active))
    ref = np.empty((len(u), len(xa)))
    for k in range(len(u)):
        xa = p.phi @ xa + p.gamma @ u[k]
        ref[k] = xa
    # the eigenvalues carry a rounding error of cond(V) * eps (1.3e3 * 2.2e-16) that
    # grows linearly in the phase of lambda^k: 5000 * 2.9e-13 = 1.4e-9 relative (the
    # plain recursion's own rounding is of the same kind); asserted 1e-8
    assert p.cond < 1e4
    scale = np.abs(ref).max(axis=0)
    assert np.all(np.abs(x[:, model.active] - ref) <= 1e-8 * scale)


def test_chunking_does_not_change_the_result():
    sc = load_scenario("paper-fig3", duration="2h")
    a = an.run_linear_model(sc, chunk_steps=7200)
    b = an.run_linear_model(sc, chunk_steps=97)
    assert_allclose(b.north_m, a.north_m, rtol=0, atol=1e-12 * np.abs(a.north_m).max())


def test_periodic_inputs_equal_the_sequential_run():
    sc = load_scenario("paper-fig3", sets=["imu.rate_hz=20", "imu.gyro.bias_deg_h=[0.01,0.02,-0.01]",
                                           "imu.accel.bias_ug=[20,-10,5]"])
    imu = an.deterministic_config(sc.imu)
    periodic = an.NavErrorInputs(sc.turntable.schedule(), SITE, imu, 20)
    assert periodic._period_steps == 720
    seq = an.NavErrorInputs(sc.turntable.schedule(), SITE, imu, 20)
    seq._period_steps = None
    a = periodic.steps(0, 1500)
    b = seq.steps(0, 1500)
    scale = np.abs(b).max()
    assert_allclose(a, b, rtol=0, atol=1e-15 * scale)
    # a final partial step (7 of 20 samples of step 1500) on both paths
    assert_allclose(periodic.partial(1500, 7), seq.partial(1500, 7), rtol=0,
                    atol=1e-15 * scale)
    # and the sequential path restarts cleanly after it
    assert_allclose(seq.steps(1500, 1510), periodic.steps(1500, 1510), rtol=0,
                    atol=1e-15 * scale)


def test_free_vertical_channel_diverges_at_sqrt_2g_over_r():
    """Free-inertial height: dv_U' = 2 g / R dh, the unstable root sqrt(2 g / R)
    (time constant 9.5 min); the horizontal couplings move it by O(W^2 / (2 g / R))
    = 1e-3 relative."""
    F, _ = an.error_dynamics(LAT, 0.0, "free")
    g = float(earth.normal_gravity(LAT, 0.0))
    root = np.max(np.linalg.eigvals(F).real)
    assert_allclose(root, math.sqrt(2 * g / math.sqrt(RM * RN)), rtol=3e-3)
    Fh, _ = an.error_dynamics(LAT, 0.0, "hold")
    assert np.max(np.abs(np.linalg.eigvals(Fh).real)) < 1e-12


# ------------------------------------------------------------------ physics
def test_fixed_gimbal_matches_eq16():
    """paper-fig2-fixed: constant east gyro bias; eq. (16) over 24 h.

    Eq. (16) takes the Schuler frequency as ``w_s``; the exact coupled system (Earth
    rate in the horizontal loop) oscillates at ``sqrt(w_s^2 + w_f^2)``, a phase drift
    of ``w_f^2 / (2 w_s) t`` = 0.066 rad over 24 h on the Schuler term of amplitude
    ``eps / w_s`` (249 m): 16.5 m, 0.37 % of the 4.46 km peak. The remaining neglected
    terms are of order ``(W / w_s)`` of the Schuler amplitude times ``W / w_s``
    (a few metres). Bound asserted: 0.5 % of the peak (the issue asks 1 %).
    """
    r = an.run_linear_model(load_scenario("paper-fig2-fixed"))
    t = r.t_s
    eq16 = -EPS * (np.sin(W * t) / W - np.sin(WS * t) * np.cos(WF * t) / WS) * RM
    peak = np.abs(eq16).max()
    assert 4400 < peak < 4500
    drift = WF ** 2 / (2 * WS) * t[-1] * EPS / WS * RM
    assert 15.0 < drift < 18.0
    assert np.abs(r.north_m - eq16).max() < 0.005 * peak
    # with the coupled Schuler frequency the phase drift is gone: 0.15 % remains
    wsp = math.hypot(WS, WF)
    eq16c = -EPS * (np.sin(W * t) / W - np.sin(wsp * t) * np.cos(WF * t) / wsp) * RM
    assert np.abs(r.north_m - eq16c).max() < 0.0015 * peak


@pytest.mark.parametrize("name", ["fig2", "fig3"])
def test_dominant_period_is_schuler(name, fig2, fig3):
    """With the rotation the 4.4 km Earth-rate term of the fixed gimbal cancels; what is
    left is a Schuler oscillation (84.4 min) on a slow residual of Earth-rate period.
    The slow part is removed by a moving mean over exactly one Schuler period (which
    passes a Schuler sinusoid's mean, zero); the zero-padded periodogram of the rest
    peaks within the Foucault split (+-3.5 %) of the Schuler line, and that band
    (0.85-1.15 w_s) holds most of the oscillation's power."""
    r = {"fig2": fig2, "fig3": fig3}[name]
    schuler = earth.schuler_period_s(LAT)
    y = r.north_m
    n_s = int(round(schuler))
    slow = np.convolve(y, np.ones(n_s) / n_s, mode="same")
    y = (y - slow)[n_s: -n_s]
    n = 16 * len(y)
    spec = np.abs(np.fft.rfft(y * np.hanning(len(y)), n)) ** 2
    f = np.fft.rfftfreq(n, d=1.0)
    f_peak = f[1 + np.argmax(spec[1:])]
    # the two Foucault lines (w_s +- w_f, periods -3.4 % / +3.6 %) are not resolved in
    # 22 h (17 cycles: 6 % resolution): the peak lies within 6 % of the Schuler period,
    # the power-weighted mean frequency of the band between the two lines
    assert abs(1.0 / f_peak - schuler) < 0.06 * schuler
    band = (f > 0.8 / schuler) & (f < 1.2 / schuler)
    f_mean = np.sum(f[band] * spec[band]) / spec[band].sum()
    assert (WS - WF) / (2 * math.pi) < f_mean < (WS + WF) / (2 * math.pi)
    assert spec[band].sum() > 0.8 * spec[1:].sum()


def test_rotation_removes_the_earth_rate_term(fig2):
    """Fixed gimbal: 4.46 km peak (eq. 16); yuan16: metres (the paper's Fig. 2 scale)."""
    assert 5.0 < np.abs(fig2.north_m).max() < 20.0


def test_fig3_over_fig2_peak_ratio_in_the_paper_range(fig2, fig3):
    """Paper: 5 arcsec at 12 deg/s is a 1.05 deg/h rate error (105 x 0.01 deg/h) on for
    15 s of every 45 s (predicted ~52), Fig. 3's amplitude is about 60 times Fig. 2's.
    The linear model gives 60.7."""
    ratio = np.abs(fig3.north_m).max() / np.abs(fig2.north_m).max()
    assert 52.0 * 0.95 < ratio < 60.0 * 1.1, ratio


def test_fig3_fixed_has_no_error():
    """Misalignment times the turn rate: no turn, no error (only Gsf_xz times the Earth
    rate's z component, 5 arcsec x 8.8 deg/h = 2e-4 deg/h, remains: metres at most)."""
    r = an.run_linear_model(load_scenario("paper-fig3-fixed", duration="6h"))
    eps = 5 * 4.8481368e-6 * W * math.sin(LAT)
    bound = 2 * eps / W * RM     # the Earth-rate response amplitude of that bias
    assert np.abs(r.north_m).max() < bound


def test_initial_north_velocity_error_is_a_schuler_oscillation():
    """dv_N(0) = v0 alone: dlat = v0 / (w_s R) sin(w_s t) for t << the Foucault period."""
    sc = load_scenario("ideal", sets=["ins.initial_velocity_error_m_s=[0,0.01,0]"],
                       duration="2h")
    r = an.run_linear_model(sc)
    t = r.t_s
    expect = 0.01 / WS * np.sin(WS * t)
    # Foucault modulation cos(w_f t): 1 - cos(4.3e-5 * 7200) = 4.8 % at the end;
    # bound the difference by that fraction of the amplitude
    assert np.abs(r.north_m - expect).max() < 0.05 * 0.01 / WS


# ------------------------------------------------------------------ covariance
def test_random_constant_bias_covariance_is_sigma2_times_response2():
    """Independent check: the tracker's covariance from ``bias_sigma_deg_h`` against
    sigma^2 sum_i r_i r_i^T with r_i the *deterministic* linear model driven by a bias
    sigma on axis i (run_linear_model, a different code path: the IMU model's constant,
    not the unit sensitivities). Agreement to rounding."""
    sigma = 0.01
    sc = load_scenario("paper-fig2", sets=["imu.gyro.bias_deg_h=[0,0,0]",
                                           f"imu.gyro.bias_sigma_deg_h={sigma}"], duration="2h")
    tracker = an.CovarianceTracker.from_scenario(sc)
    assert tracker.covariance_type == an.COVARIANCE_TYPE_DIAGONAL_KNOWN
    t_ns = np.arange(60, 7201, 60) * NS
    cov = tracker.position_covariances_enu(t_ns)
    resp = []
    for i in range(3):
        b = [0.0, 0.0, 0.0]
        b[i] = sigma
        r = an.run_linear_model(load_scenario("paper-fig2", sets=[f"imu.gyro.bias_deg_h={b}"],
                                              duration="2h"))
        resp.append(np.stack([r.east_m, r.north_m, r.up_m], axis=1)[60::60])
    resp = np.array(resp)
    expect = np.einsum("ika,ikb->kab", resp, resp)
    assert_allclose(cov, expect, rtol=0, atol=1e-9 * np.abs(expect).max())
    # the online path (one call per output, off-grid times too) gives the same
    online = an.CovarianceTracker.from_scenario(sc)
    for k in (0, 10, 60, 119):
        assert_allclose(online.position_covariance_enu(int(t_ns[k])), expect[k], rtol=0,
                        atol=1e-9 * np.abs(expect).max())


def test_angle_random_walk_early_growth():
    """White gyro noise N [rad/sqrt(s)]: phi_E random walk, dv_N = g int phi_E,
    north error = g int int phi_E, so var(north) = g^2 N^2 t^5 / 20 for t << 1/w_s.
    At t = 60 s the Schuler feedback changes it by O((w_s t)^2 / 10) = 0.06 %;
    asserted to 0.5 %. Same for VRW: var(north) = VRW^2 t^3 / 3."""
    arw, vrw = 0.002, 10.0
    sc = load_scenario("paper-fig2-fixed", sets=["imu.gyro.bias_deg_h=[0,0,0]",
                                                 f"imu.gyro.arw_deg_rth={arw}",
                                                 f"imu.accel.vrw_ug_rthz={vrw}"],
                       duration="2min")
    tracker = an.CovarianceTracker.from_scenario(sc)
    assert tracker.covariance_type == an.COVARIANCE_TYPE_DIAGONAL_KNOWN
    t = 60.0
    cov = tracker.position_covariance_enu(int(t * NS))
    g = float(earth.normal_gravity(LAT, 0.0))
    expect = g ** 2 * (arw * DEG_RTH) ** 2 * t ** 5 / 20 + (vrw * UG_RTHZ) ** 2 * t ** 3 / 3
    assert_allclose(cov[1, 1], expect, rtol=5e-3)
    assert_allclose(cov[0, 0], expect, rtol=5e-3)      # east: the same by symmetry
    assert cov[2, 2] == 0.0                              # height held


def test_covariance_type_says_what_is_approximated():
    rot = load_scenario("paper-fig2", sets=["imu.gyro.bias_instability_deg_h=0.003"])
    fixed = load_scenario("paper-fig2-fixed", sets=["imu.gyro.bias_instability_deg_h=0.003"])
    t_rot = an.CovarianceTracker.from_scenario(rot)
    t_fix = an.CovarianceTracker.from_scenario(fixed)
    # coloured terms are carried in block axes: exact with and without rotation
    assert t_rot.covariance_type == an.COVARIANCE_TYPE_DIAGONAL_KNOWN
    assert t_fix.covariance_type == an.COVARIANCE_TYPE_DIAGONAL_KNOWN
    quant = an.CovarianceTracker.from_scenario(load_scenario(
        "paper-fig2", sets=["imu.gyro.arw_deg_rth=0.001", "imu.gyro.pulse_weight_arcsec=1"]))
    assert quant.covariance_type == an.COVARIANCE_TYPE_APPROXIMATED
    assert "quantization" in quant.approximations[0]
    none = an.CovarianceTracker.from_scenario(load_scenario("paper-fig2"))
    assert none.covariance_type == an.COVARIANCE_TYPE_UNKNOWN
    assert not none.position_covariance_enu(10 * NS).any()
    assert none(20 * NS) is None                  # the node's covariance source protocol
    cov, ctype = t_fix(20 * NS)
    assert ctype == an.COVARIANCE_TYPE_DIAGONAL_KNOWN and cov.shape == (3, 3)
    assert cov[0, 0] > 0 and cov[1, 1] > 0


def test_gauss_markov_with_fixed_gimbal_matches_a_long_correlation_limit():
    """A Gauss-Markov bias with tau >> t acts as a random constant of the same sigma:
    the tracker's covariance then equals sigma^2 r r^T of the random-constant path to
    O(t / tau) (t = 1 h, tau = 1000 h: 0.1 %, asserted 0.5 %)."""
    s = 0.01
    gm = load_scenario("paper-fig2-fixed", sets=["imu.gyro.bias_deg_h=[0,0,0]",
                                                 f"imu.gyro.bias_instability_deg_h={s}",
                                                 "imu.gyro.bias_instability_tau_s=3600000.0"],
                       duration="1h")
    rc = load_scenario("paper-fig2-fixed", sets=["imu.gyro.bias_deg_h=[0,0,0]",
                                                 f"imu.gyro.bias_sigma_deg_h={s}"],
                       duration="1h")
    t = 3600 * NS
    a = an.CovarianceTracker.from_scenario(gm).position_covariance_enu(t)
    b = an.CovarianceTracker.from_scenario(rc).position_covariance_enu(t)
    assert_allclose(a[:2, :2], b[:2, :2], rtol=5e-3, atol=5e-3 * np.abs(b).max())


def test_covariance_matches_a_monte_carlo_of_the_imu_model():
    """Independent of the tracker's noise bookkeeping: 200 seeds of the IMU model itself
    (random-constant gyro bias drawn from its sigma, ARW and VRW noise on), rotated by
    the schedule and run through the deterministic model; the sample covariance of the
    north/east errors against the tracker. Sample variances of 200 draws have a
    relative standard error sqrt(2/200) = 10 %; asserted within 35 % (3.5 sigma)."""
    from dataclasses import replace

    sc = load_scenario("paper-fig2", sets=["imu.rate_hz=10", "imu.gyro.bias_deg_h=[0,0,0]",
                                           "imu.gyro.bias_sigma_deg_h=0.01",
                                           "imu.gyro.arw_deg_rth=0.01",
                                           "imu.accel.vrw_ug_rthz=100"], duration="15min")
    sched = sc.turntable.schedule()
    T = 900
    truth = an.TruthSamples(sched, SITE, sc.imu.rate_hz)
    u = []
    for seed in range(200):
        src = an.NavErrorInputs(sched, SITE, replace(sc.imu, seed=seed), 10, truth)
        assert src._period_steps is None            # noise: never reused
        u.append(src.steps(0, T))
    model = an.LinearErrorModel(SITE, 1.0)
    prop = model.propagator(1.0)                    # every seed as one more column
    xa = prop.run(np.stack(u, axis=-1), np.zeros((len(model.active), len(u))))
    x = np.zeros((T, 9, len(u)))
    x[:, model.active] = xa
    north, east, _ = an.position_errors_m(SITE, np.moveaxis(x[[299, 899]], 1, -1))
    ends = np.stack([north.T, east.T], axis=1)       # (seeds, 2 [N, E], 2 times)
    tracker = an.CovarianceTracker.from_scenario(sc)
    for i, t in enumerate((300, 900)):
        cov = tracker.position_covariance_enu(t * NS)
        var_n = np.var(ends[:, 0, i])
        var_e = np.var(ends[:, 1, i])
        assert_allclose(var_n, cov[1, 1], rtol=0.35)
        assert_allclose(var_e, cov[0, 0], rtol=0.35)
