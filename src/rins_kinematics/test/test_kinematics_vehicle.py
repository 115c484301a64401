"""The vehicle model and the exact IMU truth of the moving vehicle.

Consistency: the velocity, acceleration (specific force) and angular rate of the
trajectory against fourth-order central differences of its position and attitude;
the truth increments against ``scipy.integrate.quad`` of an independently composed
integrand (vehicle attitude times gimbal attitude at each node, no shared code path
beyond the trajectory's pointwise values, which the first tests check).
"""
import dataclasses

import numpy as np
import pytest
from scipy import integrate

from rins_common import earth
from rins_common.errors import UserError
from rins_common.gravity_field import GravityConfig, GravityField
from rins_common.rotation import quat_conj, quat_rotate, quat_to_dcm
from rins_common.site import Site
from rins_common.timing import sample_times_ns
from rins_common.units import DEG, KNOT, NS
from rins_kinematics.route import loads as loads_route
from rins_kinematics.schedule import yuan16
from rins_kinematics.truth import Truth, VehicleTruth, vehicle_truth_state
from rins_kinematics.vehicle import Vehicle, VehicleConfig

SITE = Site(36.0, 127.0, 0.0)
POLE_START = Site(89.5, 10.0, 0.0)
CASES = {
    "moored": (dict(motion="moored"), SITE),
    "transit": (dict(motion="transit", heading_deg=40.0, sea_state="rough"), SITE),
    "polar": (dict(motion="transit", heading_deg=0.0), POLE_START),
    "random": (dict(motion="transit", random_sea=True, sea_seed=7, sea_state="rough"), SITE),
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
    _check_derivatives(_vehicle(name), t0)


def _check_derivatives(v, t0):
    """The checks of test_rates_and_specific_force_are_derivatives at ``t0``."""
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
    vehicle to rounding (independent code: quadrature of the composed rates). The
    velocity increments come from differences of two block antiderivative values of up
    to ``L/2 |f|`` = 10 m/s each (degree 20, 2 s blocks): a few units of 1e-15 m/s of
    rounding, so 1e-14 (the angle increments' antiderivatives are 1e-5 rad: 1e-17)."""
    sched = yuan16()
    v = Vehicle(VehicleConfig.from_dict({"motion": "moored", "sea_state": "none"}), SITE)
    t = sample_times_ns(100.0, 0, 73_001)                        # a cycle and a bit
    dth, dv = VehicleTruth(sched, v).increments(t)
    dth0, dv0 = Truth(sched, SITE).increments(t)
    np.testing.assert_allclose(dth, dth0, rtol=0, atol=1e-17)
    np.testing.assert_allclose(dv, dv0, rtol=0, atol=1e-14)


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


def _check_against_quad(v, sched, t):
    """The first two samples of ``t``: VehicleTruth against ``quad`` split at the schedule's
    and the route's breakpoints, to the issue's 1e-12 rad and 1e-10 m/s."""
    dth, dv = VehicleTruth(sched, v).increments(t)
    for i in range(2):
        a, b = t[i] / NS, t[i + 1] / NS
        cuts = np.concatenate([sched.breakpoints(int(t[i]), int(t[i + 1])),
                               v.breakpoints(int(t[i]), int(t[i + 1]))]) / NS
        edges = [a, *sorted(x for x in cuts if a < x < b), b]
        ref = np.zeros(6)
        for c in range(6):
            for lo, hi in zip(edges[:-1], edges[1:]):
                ref[c] += integrate.quad(lambda s, c=c: _integrand(v, sched, s, c), lo, hi,
                                         epsabs=1e-16, epsrel=1e-13, limit=200)[0]
        np.testing.assert_allclose(dth[i], ref[:3], rtol=0, atol=1e-12)
        np.testing.assert_allclose(dv[i], ref[3:], rtol=0, atol=1e-10)


@pytest.mark.parametrize("name", list(CASES))
@pytest.mark.parametrize("rate_hz,k0", [(100.0, 1495), (100.0, 3000), (10.0, 148), (1.0, 45)])
def test_increments_match_adaptive_quadrature(name, rate_hz, k0):
    """The issue's tolerances, 1e-12 rad and 1e-10 m/s, on samples in a stop, across a
    turn start (15 s), inside a turn and at 1 Hz (several panels), against ``quad``
    split at the piece boundaries."""
    sched = yuan16(accel_deg_s2=6.0) if k0 == 3000 else yuan16()
    v = _vehicle(name)
    t = sample_times_ns(rate_hz, k0, k0 + 3)
    _check_against_quad(v, sched, t)


@pytest.mark.parametrize("lever", [(0.0, 0.0, 0.0), (0.1, -0.05, 0.12)])
def test_chunking_invariance(lever):
    """Bit for bit: the blocks are fixed intervals of absolute time and their coefficients
    are summed in a fixed order, so how the samples are chunked cannot change a number."""
    sched = yuan16()
    vt = VehicleTruth(sched, _vehicle("transit"), lever)
    t = sample_times_ns(100.0, 0, 5001)
    whole = vt.increments(t)
    parts = [vt.increments(t[i:j + 1]) for i, j in ((0, 1234), (1234, 1500), (1500, 5000))]
    for a, b in zip(whole, (np.concatenate([p[k] for p in parts]) for k in range(2))):
        np.testing.assert_array_equal(a, b)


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


def _omega_f_in_piece(v, sched, t_s, idx, start_s):
    """omega_ib_b and f_b (centre) at t_s with the gimbal on piece ``idx`` (started at
    ``start_s``, absolute), continued analytically past its ends (for differences)."""
    _, rate, q_vb = sched.eval_pieces(np.array([idx]), np.array([t_s - start_s]))
    _, _, w_iv_v, f_v, _, _ = v.kinematics(np.array([t_s]))
    q_bv = quat_conj(q_vb)
    w_b = quat_rotate(q_bv, w_iv_v)[0] + sched.pieces.axis_i[idx] * rate[0]
    return w_b, quat_rotate(q_bv, f_v)[0]


def _lever_dv_reference(v, sched, a, b, r):
    """int f_b + alpha x r + w x (w x r) over [a, b] by quad per piece, plus the velocity
    steps (w(b+) - w(b-)) x r at the piece boundaries in [a, b) (a on a boundary included)."""
    h = 1e-3
    ref = np.zeros(3)
    a_ns, b_ns = int(round(a * NS)), int(round(b * NS))
    bps = [int(x) for x in sched.breakpoints(a_ns - 1, b_ns)]
    edges = [a_ns, *[x for x in bps if a_ns < x < b_ns], b_ns]
    for lo, hi in zip(edges[:-1], edges[1:]):
        _, idx, tau = sched.locate(np.array([lo]))
        start = lo / NS - tau[0]

        def fsen(s, c, idx=idx[0], start=start):
            w, f = _omega_f_in_piece(v, sched, s, idx, start)
            ws = [_omega_f_in_piece(v, sched, s + k * h, idx, start)[0] for k in (-2, -1, 1, 2)]
            alpha = (ws[0] - 8.0 * ws[1] + 8.0 * ws[2] - ws[3]) / (12.0 * h)
            return (f + np.cross(alpha, r) + np.cross(w, np.cross(w, r)))[c]
        for c in range(3):
            ref[c] += integrate.quad(lambda s, c=c: fsen(s, c), lo / NS, hi / NS,
                                     epsabs=1e-16, epsrel=1e-13, limit=200)[0]
    for bp in [x for x in bps if a_ns <= x < b_ns and x > 0]:
        _, i_after, tau_after = sched.locate(np.array([bp]))
        _, i_before, tau_b = sched.locate(np.array([bp - 1]))
        w_after = _omega_f_in_piece(v, sched, bp / NS, i_after[0], bp / NS - tau_after[0])[0]
        w_before = _omega_f_in_piece(v, sched, bp / NS, i_before[0],
                                     (bp - 1) / NS - tau_b[0])[0]
        ref += np.cross(w_after - w_before, r)
    return ref


@pytest.mark.parametrize("name", ["moored", "transit"])
@pytest.mark.parametrize("rate_hz,k0,sched", [
    (100.0, 2999, yuan16()), (1.0, 44, yuan16()), (100.0, 4635, yuan16(rate_deg_s=11.0)),
    (10.0, 299, yuan16(accel_deg_s2=6.0)), (100.0, 1495, yuan16())])
def test_lever_arm_on_a_moving_vehicle_matches_quadrature(name, rate_hz, k0, sched):
    """imu.lever_arm_m on a moving vehicle: f_b + alpha x r + omega x (omega x r) with the
    block's total inertial rate, and the velocity steps of the offset sensors where the
    gimbal rate jumps (turn start on the stamp 30 s, turn end on the 1 Hz stamp 45 s, inside
    a sample at 46.364 s at 11 deg/s; a ramp at 30 s; a stop). The reference takes
    alpha by fourth-order differences (h = 1 ms: truncation ~ h^4 |w^(5)| < 1e-14 rad/s^2,
    rounding ~ 1e-16 |w| / h < 1e-13 rad/s^2, times |r| = 0.17 m and T <= 1 s: below 1e-13
    m/s), so 1e-10 m/s as for the centre."""
    r = np.array([0.1, -0.05, 0.12])
    v = _vehicle(name)
    t = sample_times_ns(rate_hz, k0, k0 + 3)
    _, dv = VehicleTruth(sched, v, r).increments(t)
    for i in range(2):
        ref = _lever_dv_reference(v, sched, t[i] / NS, t[i + 1] / NS, r)
        np.testing.assert_allclose(dv[i], ref, rtol=0, atol=1e-10)


ROUTE = """
waypoints:
  - {lat_deg: 36.008, lon_deg: 127.006}
  - [36.012, 127.016]
  - [36.004, 127.024]
speed_kn: [15, 15, 10]
turn_radius_m: 300
"""


def _route_vehicle(sea="rough"):
    """Site -> three waypoints: a cruise, a 300 m turn to starboard (123 s), a turn to
    port, a slowing ramp 15 -> 10 kn (51 s), then the last course held."""
    cfg = VehicleConfig.from_dict({"motion": "transit", "sea_state": sea})
    return Vehicle(dataclasses.replace(cfg, route=loads_route(ROUTE, "route")), SITE)


def _rhumb_vehicle(heading):
    return Vehicle(VehicleConfig.from_dict({"motion": "transit", "track": "rhumb",
                                            "heading_deg": heading}), SITE)


def test_route_segments_are_derivatives_of_the_position_and_attitude():
    """Inside every segment of a route (cruise, turns, ramp, the last course), and on
    rhumb lines (oblique and east-west), the same fourth-order difference checks."""
    v = _route_vehicle()
    starts = v.seg_t0_ns / NS
    assert len(starts) == 6
    for a, b in zip(starts, [*starts[1:], starts[-1] + 100.0]):
        _check_derivatives(v, float(np.round(0.5 * (a + b) * 1024) / 1024))
    for heading in (45.0, 90.0, 200.0):
        for t0 in (0.5, 1234.5625):
            _check_derivatives(_rhumb_vehicle(heading), t0)


def test_route_turns_and_rhumb_course():
    """The turn rate is v / R (1.47 deg/s at 15 kn, 300 m, to starboard: the course grows)
    changing by it; the speeds are the legs' (within the flattening); a rhumb line keeps
    its course exactly and its speed within the flattening."""
    v = _route_vehicle(sea="none")
    s0 = v.seg_t0_ns / NS
    t = np.array([s0[1] + 1.0, s0[1] + 21.0, s0[5] + 10.0])
    st = v.state((t * NS).astype(np.int64))
    course = np.arctan2(st.vel_n[:, 0], st.vel_n[:, 1])
    np.testing.assert_allclose(np.diff(course[:2]) / 20.0, 15 * KNOT / 300.0, rtol=5e-3)
    np.testing.assert_allclose(np.hypot(st.vel_n[2, 0], st.vel_n[2, 1]), 10 * KNOT, rtol=4e-3)
    for heading in (45.0, 90.0, 200.0):
        r = _rhumb_vehicle(heading).state(np.array([0, 7200, 20000]) * NS)
        c = np.arctan2(r.vel_n[:, 0], r.vel_n[:, 1]) / DEG % 360.0
        np.testing.assert_allclose(c, heading, atol=1e-9)
        np.testing.assert_allclose(np.hypot(r.vel_n[:, 0], r.vel_n[:, 1]), 15 * KNOT, rtol=4e-3)


@pytest.mark.parametrize("seg,rate_hz", [(1, 100.0), (2, 100.0), (1, 1.0), (4, 10.0)])
def test_route_increments_match_quadrature_across_segment_boundaries(seg, rate_hz):
    """Samples holding a turn start (seg 1), a turn end (2) and a ramp start (4), against
    quad split at the schedule's and the route's breakpoints."""
    sched = yuan16()
    v = _route_vehicle()
    b = int(v.seg_t0_ns[seg])
    k0 = int(b * rate_hz // NS) - 1
    t = sample_times_ns(rate_hz, k0, k0 + 3)
    assert t[1] < b < t[2]
    _check_against_quad(v, sched, t)


def test_rhumb_increments_match_quadrature():
    sched = yuan16()
    v = _rhumb_vehicle(45.0)
    t = sample_times_ns(100.0, 3000, 3003)
    dth, dv = VehicleTruth(sched, v).increments(t)
    for i in range(2):
        ref = [sum(integrate.quad(lambda s, c=c: _integrand(v, sched, s, c), t[i] / NS,
                                  t[i + 1] / NS, epsabs=1e-16, epsrel=1e-13)[:1])
               for c in range(6)]
        np.testing.assert_allclose(dth[i], ref[:3], rtol=0, atol=1e-12)
        np.testing.assert_allclose(dv[i], ref[3:], rtol=0, atol=1e-10)


BAD_ROUTES = [
    ("waypoints: []", "waypoints"),
    ("waypoints: [[36.1, 127.1]]\nturn_radius_m: 300\nspeed: 3", "speed: unknown key"),
    ("waypoints: [[96.1, 127.1]]\nturn_radius_m: 300", r"waypoints\[0\]: lat_deg: 96.1"),
    ("waypoints: [{lat: 36.1, lon_deg: 127}]\nturn_radius_m: 300", r"waypoints\[0\]"),
    ("waypoints: [[36.1, 127.1]]", "exactly one"),
    ("waypoints: [[36.1, 127.1]]\nturn_radius_m: 300\nturn_rate_deg_s: 1", "exactly one"),
    ("waypoints: [[36.1, 127.1]]\nturn_radius_m: 20", "turn_radius_m: 20 .*allowed: >= 29.7"),
    ("waypoints: [[36.1, 127.1]]\nturn_rate_deg_s: 20", "turn_rate_deg_s: 20 .*allowed: <="),
    ("waypoints: [[36.1, 127.1], [36.2, 127.1]]\nspeed_kn: [15]\nturn_radius_m: 300",
     "speed_kn.*one per leg"),
    ("waypoints: [[36.1, 127.1]]\nspeed_kn: 0\nturn_radius_m: 300", "speed_kn: 0"),
    ("waypoints: [[36.1, 127.1]\nturn_radius_m: 300", "route"),
    ("waypoints: [[36.1, 127.1]]\nturn_radius_m: 300\nturn_radius_m: 400", "duplicated"),
]


@pytest.mark.parametrize("text,match", BAD_ROUTES)
def test_bad_route_files_name_key_value_and_allowed(text, match):
    with pytest.raises(UserError, match=match):
        loads_route(text, "route")


@pytest.mark.parametrize("text,match", [
    ("waypoints: [[36.0005, 127.0005], [36.001, 127.0]]\nturn_radius_m: 2000",
     r"waypoints\[0\]: .* too close"),
    ("waypoints: [[36.1, 127.0], [36.0, 127.0]]\nturn_radius_m: 300", r"change of course"),
    ("waypoints: [[36.0, 127.0]]\nturn_radius_m: 300", r"waypoints\[0\]: is the start"),
    ("waypoints: [[36.1, 127.0], [36.1, 127.0]]\nturn_radius_m: 300", r"waypoints\[1\]"),
])
def test_impossible_routes_are_bad_input(text, match):
    cfg = VehicleConfig.from_dict({"motion": "transit"})
    with pytest.raises(UserError, match=match):
        Vehicle(dataclasses.replace(cfg, route=loads_route(text, "route")), SITE)


def test_route_file_keys_are_validated(tmp_path):
    with pytest.raises(UserError, match=r"vehicle\.route_file: .*cannot be read"):
        VehicleConfig.from_dict({"motion": "transit", "route_file": str(tmp_path / "no.yaml")})
    f = tmp_path / "r.yaml"
    f.write_text(ROUTE)
    with pytest.raises(UserError, match=r"vehicle\.route_file: .*allowed: only with"):
        VehicleConfig.from_dict({"motion": "moored", "route_file": str(f)})
    assert VehicleConfig.from_dict({"motion": "transit", "route_file": str(f)}).route is not None


def test_rhumb_towards_the_pole_is_refused_past_89_deg():
    cfg = VehicleConfig.from_dict({"motion": "transit", "track": "rhumb", "heading_deg": 10})
    near = Site(88.9, 10.0, 0.0)          # 0.1 deg = 11.1 km at 7.6 m/s north: 0.41 h
    cfg.check_duration(near, 1200.0)
    with pytest.raises(UserError, match=r"vehicle\.track: rhumb .*0\.41 h.*allowed: great_circle"):
        cfg.check_duration(near, 3600.0)


def test_random_sea_is_seeded_with_the_sea_states_rms_and_spectrum():
    """Same seed, same sea; another seed, another; each axis keeps the variance of the
    named sea state's sinusoids (sum A^2 / 2); the roll spectrum peaks at the roll
    resonance (10 s: 0.63 rad/s) and the heave one near the wave peak and heave
    resonance (8.8 s, 8 s: 0.71-0.79 rad/s)."""
    a = VehicleConfig.from_dict({"random_sea": True, "sea_seed": 3})
    b = VehicleConfig.from_dict({"random_sea": True, "sea_seed": 3})
    c = VehicleConfig.from_dict({"random_sea": True, "sea_seed": 4})
    d = VehicleConfig.from_dict({})
    np.testing.assert_array_equal(a.phase_rad, b.phase_rad)
    assert not np.allclose(a.phase_rad, c.phase_rad)
    assert a.amplitude.shape == (4, 32)
    np.testing.assert_allclose(np.sum(a.amplitude ** 2, axis=1), np.sum(d.amplitude ** 2, axis=1),
                               rtol=1e-12)
    w = 2.0 * np.pi / a.period_s
    assert 0.5 < w[0, np.argmax(a.amplitude[0])] < 0.8
    assert 0.6 < w[3, np.argmax(a.amplitude[3])] < 0.95


def test_random_sea_that_tips_the_ship_is_bad_input():
    """Three sinusoids summing to 80 deg are allowed; the random sea of the same RMS
    (38.7 deg) has 32 components whose amplitudes sum past 90 deg: exit 2."""
    VehicleConfig.from_dict({"roll_amplitude_deg": [50, 20, 10]})
    with pytest.raises(UserError, match=r"vehicle\.roll_amplitude_deg: .*random sea.*allowed"):
        VehicleConfig.from_dict({"roll_amplitude_deg": [50, 20, 10], "random_sea": True})


def test_simultaneous_two_axis_turns_on_a_moving_vehicle():
    """dual-continuous (both joints at once, no fixed axis in the block) composes in the
    vehicle truth too: without a sea it is the static two-axis truth (Gauss-Legendre of
    the exact attitude, rins_kinematics.two_axis) to rounding, 2e-15 of increments of
    ~2e-3 rad and ~0.1 m/s."""
    from rins_kinematics.schedule import builtin
    from rins_kinematics.two_axis import truth_for
    sched = builtin("dual-continuous")
    v = Vehicle(VehicleConfig.from_dict({"motion": "moored", "sea_state": "none"}), SITE)
    t = sample_times_ns(100.0, 0, 20001)
    dth, dv = VehicleTruth(sched, v).increments(t)
    dth0, dv0 = truth_for(sched, SITE).increments(t)
    np.testing.assert_allclose(dth, dth0, rtol=0, atol=1e-14)
    np.testing.assert_allclose(dv, dv0, rtol=0, atol=1e-14)


GRAVITY_SITE = Site(36.0, 127.0, 0.0, gravity=GravityConfig(
    deflection_xi_arcsec=4.0, anomaly_mgal=-20.0, random_anomaly_mgal=200.0,
    random_wavelength_min_km=1.0, random_wavelength_max_km=5.0, random_seed=3))


def _gravity_vehicle(site):
    return Vehicle(VehicleConfig.from_dict(dict(motion="transit", heading_deg=40.0,
                                                sea_state="rough")), site)


def test_gravity_disturbance_enters_the_vehicle_specific_force():
    """f_v = a - g_actual: with the field, f_v moves by -C_v_n dg_n of the position
    (a strong, short-wavelength field so that the check is not vacuous)."""
    v, v0 = _gravity_vehicle(GRAVITY_SITE), _gravity_vehicle(SITE)
    t = np.array([0.5, 1234.5625, 3.7 * 3600.0])
    s = v.state((t * NS).astype(np.int64))
    dg_n = GravityField(GRAVITY_SITE.gravity).disturbance_n(s.lat_rad, s.lon_rad, s.height_m)
    c_v_n = np.swapaxes(quat_to_dcm(s.rot_n_vehicle), -1, -2)
    expected = -np.einsum("nij,nj->ni", c_v_n, dg_n)
    got = v.kinematics(t)[3] - v0.kinematics(t)[3]
    assert np.min(np.linalg.norm(expected, axis=1)) > 1e-4       # > 10 mGal
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-14)


@pytest.mark.parametrize("rate_hz,k0", [(100.0, 1495), (1.0, 45)])
def test_gravity_field_increments_match_quadrature(rate_hz, k0):
    """The truth's interpolation bound covers the field along the track (1e-12 rad, 1e-10 m/s)."""
    sched = yuan16()
    v = _gravity_vehicle(GRAVITY_SITE)
    t = sample_times_ns(rate_hz, k0, k0 + 3)
    _check_against_quad(v, sched, t)
