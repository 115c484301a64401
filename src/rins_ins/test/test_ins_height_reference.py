"""The vertical channel held to an external height reference (ins.height_reference:
external, H1-H3 of rins_ins.wander) against the site hold, on a pure heave at rest."""
import numpy as np
import pytest

from rins_common import earth
from rins_common.earth import OMEGA_IE
from rins_common.errors import UserError
from rins_common.site import Site
from rins_common.timing import sample_times_ns
from rins_common.units import NS
from rins_ins.config import InsConfig
from rins_ins.navigator import Navigator
from rins_ins.strapdown import NavState

SITE = Site(36.0, 127.0, 0.0)
RATE_HZ = 100.0
AMP_M, PERIOD_S = 1.0, 8.0          # a heave of 1 m at 8 s (the moderate sea's largest)
W_HEAVE = 2.0 * np.pi / PERIOD_S


def _heave(t_s):
    """Height [m], vertical velocity [m/s] and acceleration [m/s^2] at ``t_s``."""
    return (AMP_M * np.sin(W_HEAVE * t_s), AMP_M * W_HEAVE * np.cos(W_HEAVE * t_s),
            -AMP_M * W_HEAVE ** 2 * np.sin(W_HEAVE * t_s))


def _increments(t_ns):
    """Exact increments of a body level and heading east (body = ENU) at rest but for
    the heave: rate omega_ie_n; specific force f_n = (2 W cos L v_U, 0, h'' + gamma(L, h))
    (the Coriolis term of the heave velocity, and normal gravity at the height), by
    8-node Gauss-Legendre per sample (the heave is a sinusoid: exact to rounding)."""
    t = t_ns / NS
    dt = np.diff(t)
    x, w = np.polynomial.legendre.leggauss(8)
    tq = 0.5 * (t[:-1, None] + t[1:, None]) + 0.5 * dt[:, None] * x[None, :]
    h, vu, au = _heave(tq)
    f_e = 2.0 * OMEGA_IE * np.cos(SITE.lat_rad) * vu
    f_u = au + earth.normal_gravity(SITE.lat_rad, h)
    dv = np.zeros((len(dt), 3))
    dv[:, 0] = 0.5 * dt * (f_e @ w)
    dv[:, 2] = 0.5 * dt * (f_u @ w)
    dth = np.outer(dt, earth.earth_rate_n(SITE.lat_rad))
    return dth, dv


def _east_velocity_error(config, seconds=60.0):
    """Run the Navigator over a pure heave; the east velocity error [m/s] and the height
    error [m] at the 1 Hz outputs, and the theory of the site hold,
    ``2 W cos L (h(t) - h(0))``."""
    t = sample_times_ns(RATE_HZ, 0, int(seconds * RATE_HZ) + 1)
    dth, dv = _increments(t)
    h0, vu0, _ = _heave(0.0)
    nav = Navigator(SITE, config, vehicle0=NavState(
        t_ns=0, lat_rad=SITE.lat_rad, lon_rad=SITE.lon_rad, height_m=SITE.height_m + h0,
        vel_n=np.array([0.0, 0.0, vu0]), rot_n_b=SITE.rot_n_vehicle))
    gimbal = np.tile(SITE.rot_n_vehicle, (len(dth), 1))       # no rotation
    href = SITE.height_m + _heave(t[1:] / NS)[0]             # a noise-free reference
    sol = nav.update(t, dth, dv, gimbal, href)
    h_true = SITE.height_m + _heave(sol.t_ns / NS)[0]
    theory = 2.0 * OMEGA_IE * np.cos(SITE.lat_rad) * (h_true - h0)
    return sol.vel_n[:, 0], sol.height_m - h_true, theory


def test_site_hold_misses_the_heave_coriolis_term():
    """With the height held at the site (v_U = 0) the INS misses the Coriolis term of the
    heave velocity: east velocity error 2 W cos L (h(t) - h(0)) (amplitude 1.2e-4 m/s).
    Over 60 s the Schuler feedback changes it by (w_s t)^2 / 6 = 1e-3 relative: 1 %."""
    ve, _, theory = _east_velocity_error(InsConfig(mechanization="wander"))
    amp = 2.0 * OMEGA_IE * np.cos(SITE.lat_rad) * AMP_M
    assert np.max(np.abs(theory)) > 0.99 * amp     # the samples see the whole swing
    np.testing.assert_allclose(ve, theory, rtol=0, atol=0.01 * amp)


def test_external_reference_removes_it():
    """Held to the external reference, the vertical velocity follows the heave (inertial,
    damped by the loop), so the term is gone. What is left is the kernel's Coriolis term
    taken with v_U(k-1), half a step behind the interval's mean velocity: an east error
    ``W cos L dt (v_U(t) - v_U(0))``, bounded (1e-6 m/s at 100 Hz, against the hold's
    1.2e-4 m/s); the rest is below 2 % of it. The height error stays below 1 mm."""
    cfg = InsConfig(mechanization="wander", height_reference="external")
    ve, dh, theory_hold = _east_velocity_error(cfg)
    t_s = np.arange(1, len(ve) + 1) * 1.0
    lag = OMEGA_IE * np.cos(SITE.lat_rad) / RATE_HZ * (_heave(t_s)[1] - _heave(0.0)[1])
    amp = np.max(np.abs(lag))
    assert amp < 1e-2 * np.max(np.abs(theory_hold))
    np.testing.assert_allclose(ve, lag, rtol=0, atol=0.02 * amp)
    assert np.max(np.abs(dh)) < 1e-3


def test_external_reference_without_a_stream_holds_the_site():
    """No reference stream given (a node without the topic): the site hold, unchanged."""
    t = sample_times_ns(RATE_HZ, 0, 1001)
    dth, dv = _increments(t)
    sols = []
    for cfg in (InsConfig(mechanization="wander"),
                InsConfig(mechanization="wander", height_reference="external")):
        nav = Navigator(SITE, cfg)
        sols.append(nav.update(t, dth, dv, np.tile(SITE.rot_n_vehicle, (len(dth), 1))))
    np.testing.assert_array_equal(sols[0].vel_n[:, :2], sols[1].vel_n[:, :2])
    np.testing.assert_array_equal(sols[1].height_m, SITE.height_m)


def test_external_reference_needs_wander():
    with pytest.raises(UserError, match=r"ins\.height_reference: 'external' .*"
                                        r"ins\.mechanization: 'geodetic'"):
        InsConfig.from_dict({"height_reference": "external"})
