"""The wander-azimuth mechanization against the geodetic one, and at the pole."""
import numpy as np

from rins_common.site import Site
from rins_common.timing import sample_times_ns
from rins_ins.config import InsConfig
from rins_ins.strapdown import NavState, Strapdown, initial_state
from rins_kinematics.schedule import yuan16
from rins_kinematics.truth import Truth


def _run(config, site, n, rate_hz=100.0):
    t = sample_times_ns(rate_hz, 0, n + 1)
    dth, dv = Truth(yuan16(), site).increments(t)
    sd = Strapdown(initial_state(site, config), config)
    sd.update(t, dth, dv)
    return sd.state


def _diff_m(rate_hz):
    site = Site(36.0, 127.0, 0.0)
    kw = dict(initial_velocity_error_m_s=(0.0, 1.0, 0.0))
    n = int(600 * rate_hz)
    geo = _run(InsConfig(**kw), site, n, rate_hz)
    wan = _run(InsConfig(mechanization="wander", **kw), site, n, rate_hz)
    r = 6.4e6
    return (np.hypot(geo.lat_rad - wan.lat_rad,
                     (geo.lon_rad - wan.lon_rad) * np.cos(site.lat_rad)) * r,
            np.linalg.norm(wan.vel_n - geo.vel_n), abs(np.dot(wan.rot_n_b, geo.rot_n_b)))


def test_wander_agrees_with_geodetic_away_from_the_pole():
    """Moored at 36 N, 10 min of yuan16 with a 1 m/s initial north velocity error (a
    Schuler oscillation of 750 m): both integrate the same equations in different frames.
    They differ by the geodetic kernel's Earth model at k-1 (first order in dt, W4 of
    rins_ins.wander): 1.3e-5 m and 5e-8 m/s at 100 Hz, 8.4e-6 m at 200 Hz (the difference
    shrinks with the step, by 1.5 per halving: the first-order part and a smaller one)."""
    d100, v100, c100 = _diff_m(100.0)
    d200, v200, _ = _diff_m(200.0)
    assert d100 < 5e-5 and v100 < 2e-7 and c100 > 1.0 - 1e-15
    assert 1.3 < d100 / d200 < 2.4


def test_wander_at_rest_near_the_pole_stays_put():
    """At 89.9999 N (11 m from the pole; the geodetic kernel divides by cos L there) an
    error-free unit at rest stays within 1 mm over 10 min."""
    site = Site(89.9999, 0.0, 0.0)
    st = _run(InsConfig(mechanization="wander"), site, 60_000)
    assert abs(st.lat_rad - site.lat_rad) * 6.4e6 < 1e-3
    assert np.linalg.norm(st.vel_n[:2]) < 1e-6


def test_state_roundtrip():
    """Initial geodetic state -> wander state -> geodetic state is exact to rounding."""
    cfg = InsConfig(mechanization="wander", vertical="free")
    s0 = NavState(t_ns=0, lat_rad=0.7, lon_rad=-2.0, height_m=12.0,
                  vel_n=np.array([1.0, -2.0, 0.5]), rot_n_b=np.array([0.1, 0.2, 0.3, 0.9]))
    s = Strapdown(s0, cfg).state
    assert abs(s.lat_rad - 0.7) < 1e-15 and abs(s.lon_rad + 2.0) < 1e-15
    np.testing.assert_allclose(s.vel_n, s0.vel_n, atol=1e-15)
    np.testing.assert_allclose(s.rot_n_b, s0.rot_n_b / np.linalg.norm(s0.rot_n_b), atol=1e-15)
