"""Core tests of the paper's closed form (eqs. 16-46) against independent computations."""
from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

import rins_analytic as an
from rins_analytic import closed_form as cf
from rins_common.site import Site
from rins_common.units import ARCSEC, DEG_H
from rins_kinematics.schedule import none, yuan16
from rins_tools.scenario import load_scenario

SITE = Site()
FR = cf.Frequencies.at(SITE.lat_rad)
W_R = 12.0 * math.pi / 180.0
EPS = 0.01 * DEG_H
GSF = 5.0 * ARCSEC


def _impulse(step: cf.Modal):
    """k(t) = d/dt of the step response (analytic derivative of the modal sum)."""
    return cf.Modal(step.w, -step.w * step.b, step.w * step.a)


@pytest.mark.parametrize("axis", ["e", "n", "u"])
@pytest.mark.parametrize("kind", ["cos", "sin"])
def test_modulated_response_is_the_convolution(axis, kind):
    """Eqs. 17/19/36/38 (exact forms) against trapezoid quadrature of
    int_0^t k(s) m(t - s) ds on a 2 ms grid (error (2e-3 * 0.21)^2 / 12 ~ 1.5e-8 of
    the integrand's scale): agreement to 1e-6 of the response's scale."""
    step = cf.step_response(axis, FR)
    resp = cf.modulated_response(step, W_R, kind)
    k = _impulse(step)
    mod = np.cos if kind == "cos" else np.sin
    for t in (7.5, 15.0, 300.0, 2000.0):
        s = np.linspace(0.0, t, int(t / 2e-3) + 1)
        quad = np.trapezoid(k(s) * mod(W_R * (t - s)), s)
        scale = np.abs(step.a).max() + np.abs(step.b).max()
        assert abs(resp(np.array([t]))[0] - quad) < 1e-6 * scale / W_R


def test_step_responses_start_at_zero():
    for axis in cf.AXES:
        assert abs(cf.step_response(axis, FR)(np.array([0.0]))[0]) < 1e-18


def test_pieces_reproduce_tables_1_and_2():
    """Stop 1 (attitude A): the ENU bias equals the body bias; turn 1 (about +U):
    Table 1 row 'Rotation 1': e = cos(w t) Gbx - sin(w t) Gby, n = sin Gbx + cos Gby;
    Table 2 'Rot. 1': e = cos(w t) Gsf_xz w_R, n = sin(w t) Gsf_xz w_R, u = Gsf_zz w_R."""
    sched = yuan16()
    p = cf.pieces(sched, 720.0, [1.0, 2.0, 3.0])
    assert_allclose(p[0].const_n, [1.0, 2.0, 3.0], atol=1e-15)
    assert_allclose(p[1].const_n, [0.0, 0.0, 3.0], atol=1e-15)
    assert_allclose(p[1].cos_n, [1.0, 2.0, 0.0], atol=1e-15)
    assert_allclose(p[1].sin_n, [-2.0, 1.0, 0.0], atol=1e-15)
    assert p[1].rate_rad_s == pytest.approx(W_R, rel=1e-12)
    k = np.zeros((3, 3))
    k[0, 2], k[2, 2] = GSF, 7e-6
    q = cf.pieces(sched, 720.0, [0.0, 0.0, 0.0], k)
    assert_allclose(q[0].const_n, 0.0, atol=0)                  # stops: no rate, no error
    assert_allclose(q[1].cos_n, [GSF * W_R, 0, 0], rtol=1e-12, atol=1e-20)
    assert_allclose(q[1].sin_n, [0, GSF * W_R, 0], rtol=1e-12, atol=1e-20)
    assert_allclose(q[1].const_n, [0, 0, 7e-6 * W_R], rtol=1e-12, atol=1e-20)
    assert len(p) == 32      # 16 stops and 16 turns per cycle


def test_superposition_equals_direct_convolution():
    """The eq. (28)-style accumulation (switch-on/off events, cumulative sums per mode)
    against the convolution of the analytic impulse responses with the piecewise ENU
    input evaluated pointwise, over two cycles with every bias and misalignment on."""
    sched = yuan16()
    k = np.array([[3e-6, 1e-5, 2.4e-5], [-2e-5, 1e-6, 7e-6], [5e-6, -1.5e-5, 2e-6]])
    bias = np.array([1.0, -2.0, 0.5]) * EPS
    T = 1440.0
    pcs = cf.pieces(sched, T, bias, k)
    form = cf.ClosedForm(FR, pcs)
    s = np.linspace(0.0, T, int(T / 5e-3) + 1)
    u = np.zeros((len(s), 3))
    for pc in pcs:
        sel = (s >= pc.t0_s) & (s < pc.t1_s)
        tau = s[sel] - pc.t0_s
        u[sel] = (pc.const_n + np.outer(np.cos(pc.rate_rad_s * tau), pc.cos_n)
                  + np.outer(np.sin(pc.rate_rad_s * tau), pc.sin_n))
    kern = [_impulse(cf.step_response(ax, FR)) for ax in cf.AXES]
    for t in (100.0, 740.0, 1440.0):
        m = s <= t
        quad = sum(np.trapezoid(kern[j](t - s[m]) * u[m, j], s[m]) for j in range(3))
        got = form.latitude_error_rad(np.array([t]))[0]
        # trapezoid on 5 ms steps with jumps at the switching times: O(dt) per jump
        # times the jump, 64 jumps of ~eps over 5 ms -> 1e-3 of the rate-times-time scale
        assert abs(got - quad) < 2e-3 * abs(quad) + 1e-12


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_fixed_gimbal_closed_form_matches_the_linear_model(axis):
    """No rotation, a bias on one axis: the classical responses (eq. 16 east, eq. 35
    north, the up-axis response) against the linear model over 24 h. They miss the
    Earth-rate shift of the Schuler frequency (0.37 % of the peak, see
    test_fixed_gimbal_matches_eq16) and terms O(W / w_s) of the Schuler amplitude
    (the Schuler part is 1/17 of the Earth-rate part: 0.35 %). Measured 0.38, 0.47,
    0.34 %; asserted 0.6 %."""
    bias = np.zeros(3)
    bias[axis] = EPS
    t = np.arange(0.0, 86401.0, 60.0)
    got = cf.latitude_error_m(none(), SITE.lat_rad, 0.0, t, bias)
    b = [0.0, 0.0, 0.0]
    b[axis] = 0.01
    lin = an.run_linear_model(load_scenario("paper-fig2-fixed",
                                            sets=[f"imu.gyro.bias_deg_h={b}"]))
    ref = lin.north_m[::60]
    assert np.abs(got - ref).max() < 0.006 * np.abs(ref).max()


@pytest.mark.parametrize("name", ["paper-fig2", "paper-fig3"])
def test_closed_form_vs_linear_model_at_cycle_samples(name):
    """At the once-per-cycle samples, the paper's "Equation" against the linear model.

    With the rotation the Earth-rate part cancels and the Schuler oscillation is the
    whole signal, so the classical forms' two approximations show in full:
    the Schuler phase drift ``w_f^2 / (2 w_s) t`` (0.066 rad at 24 h: up to 6.6 % of
    the amplitude) and terms O(W / w_s) = 5.9 %. Measured: 3.0 % (Fig. 2) and 4.2 %
    (Fig. 3) with the paper's w_s; with the coupled Schuler frequency the drift goes
    and 0.6 % / 2.5 % remain. Asserted: 7 % and 6 %."""
    sc = load_scenario(name)
    lin = an.run_linear_model(sc)
    terms = cf.GyroTerms.from_imu(an.deterministic_config(sc.imu))
    sched = sc.turntable.schedule()
    tc = cf.cycle_times_s(sched, sc.duration_s)
    assert len(tc) == 121
    ref = lin.north_m[tc.astype(int)]
    peak = np.abs(lin.north_m).max()
    for coupled, tol in ((False, 0.07), (True, 0.06)):
        got = cf.latitude_error_m(sched, SITE.lat_rad, 0.0, tc, terms.bias, terms.k,
                                  coupled=coupled)
        assert np.abs(got - ref).max() < tol * peak


def test_paper_truncation_keeps_the_dominant_terms():
    """Eq. (27) keeps only the constant e-axis part of the x bias, eq. (43) only the
    sine-modulated n-axis part of Gsf_xz; the paper found the rest negligible. Against
    the full closed form: within 10 % (Fig. 2: the n-axis sine term of the x bias
    during yaw turns is dropped too) and 1 % (Fig. 3) of the peak."""
    sched = yuan16()
    tc = cf.cycle_times_s(sched, 86400.0)
    k = np.zeros((3, 3))
    k[0, 2] = GSF
    for bias, kk, inc, tol in (([EPS, 0, 0], None, cf.PAPER_FIG2, 0.1),
                               ([0, 0, 0], k, cf.PAPER_FIG3, 0.01)):
        full = cf.latitude_error_m(sched, SITE.lat_rad, 0.0, tc, bias, kk)
        part = cf.latitude_error_m(sched, SITE.lat_rad, 0.0, tc, bias, kk, include=inc)
        assert np.abs(full - part).max() < tol * np.abs(full).max()


def test_accelerating_turns_are_refused():
    sched = yuan16(accel_deg_s2=6.0)
    with pytest.raises(ValueError, match="constant-rate"):
        cf.pieces(sched, 720.0, [EPS, 0, 0])
