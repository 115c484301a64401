"""The vehicle model and the exact IMU truth of the moving vehicle.

Consistency: the velocity, acceleration (specific force) and angular rate of the
trajectory against fourth-order central differences of its position and attitude;
the truth increments against ``scipy.integrate.quad`` of an independently composed
integrand (vehicle attitude times gimbal attitude at each node, no shared code path
beyond the trajectory's pointwise values, which the first tests check).
"""
import numpy as np
import pytest
from scipy import integrate

from rins_common import earth
from rins_common.errors import UserError
from rins_common.rotation import quat_conj, quat_rotate
from rins_common.site import Site
from rins_common.timing import sample_times_ns
from rins_common.units import DEG, KNOT, NS
from rins_kinematics.schedule import yuan16
from rins_kinematics.truth import Truth, VehicleTruth, vehicle_truth_state
from rins_kinematics.vehicle import Vehicle, VehicleConfig

SITE = Site(36.0, 127.0, 0.0)
POLE_START = Site(89.5, 10.0, 0.0)
CASES = {
    "moored": (dict(motion="moored"), SITE),
    "transit": (dict(motion="transit", heading_deg=40.0, sea_state="rough"), SITE),
    "polar": (dict(motion="transit", heading_deg=0.0), POLE_START),
}


def _vehicle(name):
    cfg, site = CASES[name]
    return Vehicle(VehicleConfig.from_dict(cfg), site)


def _d4(f, h):
    """Fourth-order central difference from samples at -2h, -h, 0, h, 2h (axis 0)."""
    return (f[0] - 8.0 * f[1] + 8.0 * f[3] - f[4]) / (12.0 * h)


def _c_i_e(t_s):
    a = earth.OMEGA_IE * t_s
    return np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0, 0, 1.0]])


@pytest.mark.parametrize("name", list(CASES))
@pytest.mark.parametrize("t0", [0.5, 1234.5625, 3.7 * 3600.0])
def test_rates_and_specific_force_are_derivatives(name, t0):
    """dp/dt, f = p'' + 2 W x p' + gamma u and omega_iv from C_i_v' agree with differences.

    Step 2^-10 s (and times with few bits, so every node time is exact): the truncation
    (h^4 f^(5), motions of >= 3.7 s period) is below 1e-10;
    the rounding of a 6.4e6 m position over 12 h is 1e-9 m / 1e-3 s = 1e-6 m/s (tolerance
    2e-6 m/s), of a 1e-2 m/s^2-sized difference 1e-10 (tolerance 1e-9 m/s^2), of a unit
    DCM 1e-16 / 1e-3 (tolerance 1e-11 rad/s); hours in, the phases ``w t`` of the sea
    state carry a rounding of ``eps w t`` (3e-12 rad at 3.7 h), which the difference
    turns into ``A eps w t / h``: the rate tolerance grows with ``t`` (2e-11 per 1000 s for
    the rough sea, A = 0.24 rad).
    """
    v = _vehicle(name)
    h = 2.0 ** -10
    ts = t0 + np.arange(-2, 3) * h
    pos, vel, w_iv_v, f_v, dcm_e_v, up = v.kinematics(ts)
    np.testing.assert_allclose(_d4(pos, h), vel[2], rtol=0, atol=2e-6)
    acc = _d4(vel, h)
    lat = np.arctan2(up[2, 2], np.hypot(up[2, 0], up[2, 1]))
    gamma = earth.normal_gravity(lat, v.site.height_m + v.heave_m(ts[2]))
    omega = np.array([0.0, 0.0, earth.OMEGA_IE])
    f_e = acc + 2.0 * np.cross(omega, vel[2]) + gamma * up[2]
    np.testing.assert_allclose(dcm_e_v[2].T @ f_e, f_v[2], rtol=0, atol=1e-9)
    c_iv = np.stack([_c_i_e(t) @ c for t, c in zip(ts, dcm_e_v)])
    skew = c_iv[2].T @ _d4(c_iv, h)
    np.testing.assert_allclose([skew[2, 1], skew[0, 2], skew[1, 0]], w_iv_v[2], rtol=0,
                               atol=2e-11 * max(1.0, t0 / 1000.0))


def test_state_fields_follow_the_trajectory():
    """ENU velocity, speed, heading and height of a transit, and the moored position."""
    v = _vehicle("transit")
    s = v.state(np.array([0, 600 * NS]))
    speed = np.hypot(s.vel_n[:, 0], s.vel_n[:, 1])
    np.testing.assert_allclose(speed, 15 * KNOT, rtol=4e-3)       # within the flattening
    np.testing.assert_allclose(s.height_m, v.heave_m(np.array([0.0, 600.0])), atol=1e-12)
    m = _vehicle("moored").state(np.arange(0, 100 * NS, 7 * NS))
    np.testing.assert_allclose(m.lat_rad, SITE.lat_rad, atol=1e-15)
    np.testing.assert_allclose(m.vel_n[:, :2], 0.0, atol=1e-12)


def test_polar_transit_crosses_the_pole():
    """From 89.5 N heading north at 15 kn the meridian is left for the opposite one
    (longitude + 180 deg) after 55.6 km / 7.72 m/s = 2 h, then south."""
    v = _vehicle("polar")
    s = v.state(np.array([0, 3600, 7200, 10800]) * NS)
    assert s.lat_rad[1] > s.lat_rad[0] and s.lat_rad[3] < s.lat_rad[2]
    assert np.max(s.lat_rad) < 90.0 * DEG
    np.testing.assert_allclose(s.lon_rad[3] / DEG, 10.0 - 180.0, atol=1e-9)
    assert s.vel_n[3, 1] < -7.0                                  # southbound after the pole


def test_moored_without_sea_is_the_static_truth():
    """The moving-vehicle path with no motion reproduces the closed forms of the static
    vehicle to rounding (independent code: quadrature of the composed rates)."""
    sched = yuan16()
    v = Vehicle(VehicleConfig.from_dict({"motion": "moored", "sea_state": "none"}), SITE)
    t = sample_times_ns(100.0, 0, 73_001)                        # a cycle and a bit
    dth, dv = VehicleTruth(sched, v).increments(t)
    dth0, dv0 = Truth(sched, SITE).increments(t)
    np.testing.assert_allclose(dth, dth0, rtol=0, atol=1e-17)
    np.testing.assert_allclose(dv, dv0, rtol=0, atol=2e-15)


def _integrand(v, sched, t_s, comp):
    """omega_ib_b, f_b at one time, composed here from the trajectory and the gimbal."""
    t_ns = int(np.floor(t_s * NS))
    _, idx, tau = sched.locate(np.array([t_ns]))
    tau = tau + (t_s * NS - t_ns) / NS
    _, rate, q_vb = sched.eval_pieces(idx, tau)
    _, _, w_iv_v, f_v, _, _ = v.kinematics(np.array([t_s]))
    w_b = quat_rotate(quat_conj(q_vb), w_iv_v)[0] + sched.pieces.axis_i[idx[0]] * rate[0]
    f_b = quat_rotate(quat_conj(q_vb), f_v)[0]
    return (w_b if comp < 3 else f_b)[comp % 3]


@pytest.mark.parametrize("name", list(CASES))
@pytest.mark.parametrize("rate_hz,k0", [(100.0, 1495), (100.0, 3000), (10.0, 148), (1.0, 45)])
def test_increments_match_adaptive_quadrature(name, rate_hz, k0):
    """The issue's tolerances, 1e-12 rad and 1e-10 m/s, on samples in a stop, across a
    turn start (15 s), inside a turn and at 1 Hz (several panels), against ``quad``
    split at the piece boundaries."""
    sched = yuan16(accel_deg_s2=6.0) if k0 == 3000 else yuan16()
    v = _vehicle(name)
    t = sample_times_ns(rate_hz, k0, k0 + 3)
    dth, dv = VehicleTruth(sched, v).increments(t)
    for i in range(2):
        a, b = t[i] / NS, t[i + 1] / NS
        bps = sched.breakpoints(int(t[i]), int(t[i + 1])) / NS
        edges = [a, *[x for x in bps if a < x < b], b]
        ref = np.zeros(6)
        for c in range(6):
            for lo, hi in zip(edges[:-1], edges[1:]):
                ref[c] += integrate.quad(lambda s, c=c: _integrand(v, sched, s, c), lo, hi,
                                         epsabs=1e-16, epsrel=1e-13, limit=200)[0]
        np.testing.assert_allclose(dth[i], ref[:3], rtol=0, atol=1e-12)
        np.testing.assert_allclose(dv[i], ref[3:], rtol=0, atol=1e-10)


def test_chunking_invariance():
    sched = yuan16()
    vt = VehicleTruth(sched, _vehicle("transit"))
    t = sample_times_ns(100.0, 0, 5001)
    whole = vt.increments(t)
    parts = [vt.increments(t[i:j + 1]) for i, j in ((0, 1234), (1234, 1500), (1500, 5000))]
    for a, b in zip(whole, (np.concatenate([p[k] for p in parts]) for k in range(2))):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-15)


def test_truth_state_is_the_vehicle_state():
    v = _vehicle("transit")
    tr = vehicle_truth_state(v, np.array([0, NS]))
    np.testing.assert_allclose(tr.vel_n, v.state(np.array([0, NS])).vel_n)


@pytest.mark.parametrize("data,key", [
    ({"roll_amplitude_deg": [60, 20, 15]}, "vehicle.roll_amplitude_deg"),
    ({"pitch_amplitude_deg": [89, 0.5, 0.6]}, "vehicle.pitch_amplitude_deg"),
    ({"roll_period_s": [0.1, 5, 5]}, "vehicle.roll_period_s"),
    ({"motion": "flying"}, "vehicle.motion"),
    ({"speed_kn": -1}, "vehicle.speed_kn"),
    ({"sea_state": "hurricane"}, "vehicle.sea_state"),
])
def test_bad_keys_name_key_value_and_allowed(data, key):
    with pytest.raises(UserError, match=key.replace(".", r"\.")) as exc:
        VehicleConfig.from_dict(data)
    assert "allowed" in str(exc.value) or "expected" in str(exc.value)


def test_lever_arm_refused_on_a_moving_vehicle():
    with pytest.raises(ValueError, match="lever_arm"):
        VehicleTruth(yuan16(), _vehicle("moored"), (0.1, 0.0, 0.0))
