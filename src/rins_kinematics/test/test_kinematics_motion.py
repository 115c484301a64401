"""Motion properties of compiled schedules: continuity, exact turns, zero mean attitude,
exact relative rotations, acceleration-limited turns, weeks on the integer-ns grid."""
from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from rins_common.rotation import (
    quat_conj,
    quat_from_axis_angle,
    quat_mul,
    quat_to_dcm,
    quat_to_rotvec,
)
from rins_common.units import DAY, DEG, NS
from rins_kinematics.schedule import INNER, OUTER, PHASE_STOP, PHASE_TURN, Schedule, none, yuan16

W_R = 12.0 * DEG
X = np.array([1.0, 0.0, 0.0])
Z = np.array([0.0, 0.0, 1.0])

#: Schedules every property must hold for: the paper's, a trapezoid and a triangle
#: acceleration profile (12^2/6 = 24 deg < 180: trapezoid; 12^2/0.5 = 288 > 180: triangle),
#: and a rate whose 180 deg turn is not a whole number of ns (7 deg/s: 25.714... s).
CASES = {
    "yuan16": lambda: yuan16(),
    "trapezoid": lambda: yuan16(accel_deg_s2=6.0),
    "triangle": lambda: yuan16(accel_deg_s2=0.5),
    "odd_rate": lambda: yuan16(rate_deg_s=7.0, stop_s=1.25),
}


@pytest.fixture(scope="module", params=list(CASES))
def case(request):
    return request.param, CASES[request.param]()


def turn_pieces(s: Schedule, step: int) -> np.ndarray:
    p = s.pieces
    return np.flatnonzero((p.step == step) & (p.phase == PHASE_TURN))


def rotation_angle(q_a, q_b):
    """Angle [rad] of the rotation between two attitudes (sign-insensitive)."""
    return np.linalg.norm(quat_to_rotvec(quat_mul(quat_conj(q_a), q_b)), axis=-1)


def joints_to_quat(angles):
    """rot_vehicle_imu = Rx(outer) Rz(inner), composed independently of the pieces."""
    return quat_mul(quat_from_axis_angle(X, angles[:, OUTER]),
                    quat_from_axis_angle(Z, angles[:, INNER]))


# -- continuity -----------------------------------------------------------------------
def test_no_jumps_sampled(case):
    """At 2 ms over a cycle and across the cycle boundary: the attitude and the joint
    angles never move more than (peak rate) * dt between samples; rates jump only where
    a constant-rate turn starts or ends, and never more than accel * dt otherwise."""
    name, s = case
    dt_ns = 2_000_000
    t = np.arange(0, s.cycle_ns + 20 * NS, dt_ns, dtype=np.int64)
    st = s.state(t)
    dt = dt_ns / NS
    peak = max(np.max(s.pieces.rate0), np.max(np.abs(st.rates_rad_s)))
    # 1e-9 relative: the step is peak * dt exactly in a constant-rate turn, plus rounding
    limit = peak * dt * (1 + 1e-9)
    assert np.max(np.abs(np.diff(st.angles_rad, axis=0))) <= limit
    assert np.max(rotation_angle(st.rot_vehicle_imu[:-1], st.rot_vehicle_imu[1:])) <= limit
    d_rate = np.abs(np.diff(st.rates_rad_s, axis=0))
    accel = s.steps[0].accel_deg_s2
    if accel is None:
        # jumps only in intervals that contain a turn start or end, of the full rate
        bounds = s.breakpoints(int(t[0]) - 1, int(t[-1]) + 1)
        has_bound = np.zeros(len(t) - 1, bool)
        k = np.searchsorted(t, bounds, side="left")  # t[k-1] < b <= t[k]
        has_bound[np.clip(k - 1, 0, len(t) - 2)] = True
        jumped = np.any(d_rate > 0, axis=1)
        assert not np.any(jumped & ~has_bound)
        assert_allclose(np.max(d_rate[jumped], axis=1), s.steps[0].rate_deg_s * DEG, rtol=1e-9)
    else:
        a_max = np.max(np.abs(s.pieces.accel))
        assert a_max <= accel * DEG * (1 + 1e-6)  # stretched to the ns grid: 1e-9 ish
        assert np.max(d_rate) <= a_max * dt * (1 + 1e-9)


def test_piece_boundaries_continuous(case):
    """Left limit of each piece equals the start of the next: attitude to 1e-15 rad,
    joint angles to a few ulps of 4 pi, rates exactly except at constant-rate turn ends."""
    name, s = case
    p = s.pieces
    for i in range(len(p.start_ns)):
        j = (i + 1) % len(p.start_ns)
        dur = (p.end_ns[i] - p.start_ns[i]) / NS
        th_l, rate_l, q_l = s.eval_pieces(np.array([i]), np.array([dur]))
        th_r, rate_r, q_r = s.eval_pieces(np.array([j]), np.array([0.0]))
        assert rotation_angle(q_l, q_r)[0] < 1e-15, (name, i)
        ang_l = p.joints0[i].copy()
        ang_l[p.joint[i]] += p.joint_sign[i] * th_l[0]
        ang_r = p.joints0[j] + (s.end_joints if j == 0 else 0.0)
        ang_r[p.joint[j]] += p.joint_sign[j] * th_r[0]  # sub-pieces of a turn start at theta0
        assert_allclose(ang_l, ang_r, atol=4e-15, rtol=0)
        rates_l = np.zeros(2)
        rates_l[p.joint[i]] = p.joint_sign[i] * rate_l[0]
        rates_r = np.zeros(2)
        rates_r[p.joint[j]] = p.joint_sign[j] * rate_r[0]
        if s.steps[0].accel_deg_s2 is not None:
            # ramps end at rest: r - (r / ta) ta, a rounding of r (1e-16 rad/s)
            assert_allclose(rates_l, rates_r, atol=1e-15, rtol=0)
        elif p.phase[i] == p.phase[j] or p.end_ns[i] == p.start_ns[i]:
            assert_array_equal(rates_l, rates_r)


# -- each turn exactly 180 deg ----------------------------------------------------------
def test_each_turn_exactly_180_deg(case):
    name, s = case
    p = s.pieces
    for k in range(1, len(s.steps) + 1):
        idx = turn_pieces(s, k)
        last = idx[-1]
        dur = (p.end_ns[last] - p.start_ns[last]) / NS
        theta_end = s.eval_pieces(np.array([last]), np.array([dur]))[0][0]
        assert abs(theta_end - np.pi) < 4e-15, (name, k, theta_end - np.pi)  # ~ 4 ulp(pi)
        t0, t1 = int(p.start_ns[idx[0]]), int(p.end_ns[last])
        st = s.state(np.array([t0, t1]))
        d = st.angles_rad[1] - st.angles_rad[0]
        j = p.joint[idx[0]]
        assert abs(abs(d[j]) - np.pi) < 1e-14 and d[1 - j] == 0.0, (name, k, d)
        # the rotation between the two stops: pi about the turn axis (in IMU axes)
        rel = s.relative_rotation(t0 - 1, t1 + 1)[0]
        assert_allclose(np.abs(quat_to_rotvec(rel)), np.pi * np.abs(p.axis_i[idx[0]]),
                        atol=1e-14)


def test_stop_attitudes_land_exactly(case):
    """Stops are exact attitudes (diag +-1, zero off-diagonals) whatever the profile."""
    name, s = case
    p = s.pieces
    stops = np.flatnonzero(p.phase == PHASE_STOP)
    c = quat_to_dcm(p.q_turn0[stops])
    assert_array_equal(np.abs(c) * (1 - np.eye(3)), 0.0)
    assert_array_equal(np.abs(np.diagonal(c, axis1=1, axis2=2)), 1.0)


# -- zero mean attitude over a cycle ------------------------------------------------------
def cycle_mean_dcm(s: Schedule, nodes: int = 24) -> np.ndarray:
    """(1/T) integral over one cycle of rot_vehicle_imu as a DCM.

    Gauss-Legendre on each piece: within a piece the DCM is cos/sin of a quadratic
    angle of at most pi, which 24 nodes integrate to rounding.
    """
    x, w = np.polynomial.legendre.leggauss(nodes)
    p = s.pieces
    total = np.zeros((3, 3))
    for i in range(len(p.start_ns)):
        dur = (p.end_ns[i] - p.start_ns[i]) / NS
        tau = 0.5 * dur * (x + 1.0)
        c = quat_to_dcm(s.eval_pieces(np.full(nodes, i), tau)[2])
        total += 0.5 * dur * np.einsum("k,kij->ij", w, c)
    return total / s.cycle_s


def test_cycle_mean_of_rot_n_imu_is_zero(case):
    """Over one cycle the time average of rot_n_imu applied to any constant body vector
    is zero (Table 1 stops cancel; the cos parts of 180 deg turns integrate to 0 and the
    sine parts cancel between steps 1-8 and their reversal 9-16)."""
    name, s = case
    mean = cycle_mean_dcm(s)
    assert np.max(np.abs(mean)) < 1e-12, (name, mean)
    for v in (np.array([1.0, 0, 0]), np.array([0.3, -0.5, 0.8])):
        assert np.max(np.abs(mean @ v)) < 1e-12


def test_cycle_mean_nonzero_without_the_reversed_half():
    """Control: steps 1-4 alone (+U +E -U -E, a closed 4-step scheme) leave the sine part of
    the two yaw turns: mean C[n, x] = 2 * (2 / w_R) / 180 s (each turn integrates sin to
    2/w_R). So the zero above is not an artefact of the quadrature."""
    s = Schedule.from_steps("four", yuan16().steps[:4])
    mean = cycle_mean_dcm(s)
    assert_allclose(mean[1, 0], 4.0 / W_R / 180.0, rtol=1e-12)
    assert_allclose(mean[0, 1], 0.0, atol=1e-14)  # -sin then +sin: cancels


def test_none_holds_zero():
    s = none()
    st = s.state(np.array([0, 5 * NS, 14 * int(DAY) * NS]))
    assert_array_equal(st.angles_rad, 0.0)
    assert_array_equal(st.rates_rad_s, 0.0)
    assert_array_equal(st.rot_vehicle_imu, [[0, 0, 0, 1.0]] * 3)
    assert_array_equal(st.step, 0)
    assert_array_equal(st.cycle, 0)
    assert_array_equal(st.phase, PHASE_STOP)
    assert_array_equal(s.relative_rotation([0], [10 * NS]), [[0, 0, 0, 1.0]])
    assert s.breakpoints(0, 10 * NS).size == 0


# -- attitude, joints and rates agree -----------------------------------------------------
def test_attitude_equals_rx_outer_rz_inner(case):
    """rot_vehicle_imu = Rx(outer) Rz(inner) from the reported joint angles (to a few ulps
    of angles up to 4 pi)."""
    name, s = case
    t = np.linspace(0, 2 * s.cycle_ns, 20011).astype(np.int64)
    st = s.state(t)
    assert_allclose(quat_to_dcm(st.rot_vehicle_imu), quat_to_dcm(joints_to_quat(st.angles_rad)),
                    atol=5e-15, rtol=0)


def test_rates_are_derivatives(case):
    """Joint rates and omega_vi_i against central differences (exact for polynomial angles of
    degree <= 2 within a piece; h = 1 ms keeps both points inside the piece)."""
    name, s = case
    p = s.pieces
    h = 1_000_000
    mids = ((p.start_ns + p.end_ns) // 2)[p.end_ns - p.start_ns > 4 * h]
    quarter = (p.start_ns + (p.end_ns - p.start_ns) // 4)[p.end_ns - p.start_ns > 4 * h]
    t = np.concatenate([mids, quarter])
    st = s.state(t)
    a_p, a_m = s.state(t + h).angles_rad, s.state(t - h).angles_rad
    assert_allclose((a_p - a_m) / (2 * h / NS), st.rates_rad_s, atol=1e-11)
    rel = s.relative_rotation(t - h, t + h)
    assert_allclose(quat_to_rotvec(rel) / (2 * h / NS), st.omega_vi_i, atol=1e-12)
    # at stops the rate is zero, in turns it has the commanded magnitude (peak <= rate)
    stop = st.phase == PHASE_STOP
    assert_array_equal(st.omega_vi_i[stop], 0.0)
    assert np.all(np.linalg.norm(st.omega_vi_i, axis=1) <= s.steps[0].rate_deg_s * DEG * 1.001)


# -- relative rotation ------------------------------------------------------------------
def test_relative_rotation_against_composition(case):
    """relative_rotation(t0, t1) = (Rx Rz(t0))^-1 (Rx Rz(t1)) composed from joint angles, for
    IMU-like intervals (10 ms, some across breakpoints) and long ones; chain rule holds."""
    name, s = case
    rng = np.random.default_rng(3)
    t0 = rng.integers(0, 3 * s.cycle_ns, 4000)
    bps = s.breakpoints(0, 3 * s.cycle_ns)
    t0 = np.concatenate([t0, bps - 3_000_000, bps - 10_000_000])  # straddle every boundary
    for span in (10_000_000, 7 * NS, s.cycle_ns + 12_345):
        t1 = t0 + span
        rel = s.relative_rotation(t0, t1)
        q0 = joints_to_quat(s.state(t0).angles_rad)
        q1 = joints_to_quat(s.state(t1).angles_rad)
        expect = quat_mul(quat_conj(q0), q1)
        assert np.max(rotation_angle(rel, expect)) < 5e-15, (name, span)
    # chain: rel(t0, t1) rel(t1, t2) = rel(t0, t2)
    t1, t2 = t0 + 4_000_000, t0 + 10_000_000
    chain = quat_mul(s.relative_rotation(t0, t1), s.relative_rotation(t1, t2))
    assert np.max(rotation_angle(chain, s.relative_rotation(t0, t2))) < 2e-15


def test_relative_rotation_same_piece_is_exact():
    """Within a constant-rate turn the 10 ms rotation is exactly w_R dt about the IMU-frame
    turn axis (relative 1e-13: no cancellation between two attitudes of size ~1)."""
    s = yuan16()
    t0 = np.arange(30 * NS, 45 * NS - 10_000_000, 10_000_000, dtype=np.int64)
    rel = s.relative_rotation(t0, t0 + 10_000_000)
    assert_allclose(quat_to_rotvec(rel), np.tile([0, 0, W_R * 0.01], (len(t0), 1)),
                    rtol=1e-13, atol=1e-19)
    # at a stop it is exactly the identity
    assert_array_equal(s.relative_rotation([1 * NS], [2 * NS]), [[0, 0, 0, 1.0]])


def test_breakpoints_are_turn_starts_and_ends():
    s = yuan16()
    b = s.breakpoints(0, 2 * s.cycle_ns)
    starts = {(45 * k - 15) * NS for k in range(1, 33)}
    ends = {45 * k * NS for k in range(1, 32)}  # the end of the 2nd cycle is not inside
    expect = sorted(starts | ends)
    assert_array_equal(b, expect)
    assert s.breakpoints(31 * NS, 44 * NS).size == 0
    assert_array_equal(s.breakpoints(29 * NS, 46 * NS), [30 * NS, 45 * NS])


# -- acceleration-limited turns ------------------------------------------------------------
@pytest.mark.parametrize("accel,kind,dur_s", [
    (6.0, "trapezoid", 15.0 + 2.0),                     # 180/12 + 12/6
    (0.5, "triangle", 2.0 * np.sqrt(180.0 / 0.5)),      # rate limit never reached
])
def test_accel_profile_shape(accel, kind, dur_s):
    s = yuan16(accel_deg_s2=accel)
    p = s.pieces
    idx = turn_pieces(s, 1)
    assert len(idx) == (3 if kind == "trapezoid" else 2)
    dur = (p.end_ns[idx[-1]] - p.start_ns[idx[0]]) / NS
    assert abs(dur - dur_s) <= 1e-9  # rounded to the ns grid
    assert_allclose(np.abs(p.accel[idx[[0, -1]]]), accel * DEG, rtol=1e-8)
    assert p.rate0[idx[0]] == 0.0
    peak = p.rate0[idx[1]]
    expect_peak = 12.0 * DEG if kind == "trapezoid" else accel * DEG * dur_s / 2
    assert_allclose(peak, expect_peak, rtol=1e-8)
    # turns still start 30 s after the previous step's end
    assert p.start_ns[idx[0]] == 30 * NS


# -- long runs on the integer-ns grid -----------------------------------------------------
def test_fourteen_days_land_exactly_on_stop_attitudes():
    """14 days = 1680 cycles of 720 s: the state at t + 14 d equals the state at t bit for
    bit (integer split into cycle and offset), at IMU stamps round(k 1e9 / rate)."""
    s = yuan16()
    t14 = 14 * int(DAY) * NS
    assert t14 % s.cycle_ns == 0
    rate_hz = 100.0
    k = np.arange(0, 72_000, 37) + 1
    base = np.round(k * 1e9 / rate_hz).astype(np.int64)
    k_late = k + int(14 * DAY * rate_hz)
    late = np.round(k_late * 1e9 / rate_hz).astype(np.int64)
    assert_array_equal(late - base, t14)
    a, b = s.state(base), s.state(late)
    assert_array_equal(b.cycle - a.cycle, 1680)
    for f in ("step", "phase", "time_in_step_s", "angles_rad", "rates_rad_s",
              "rot_vehicle_imu", "omega_vi_i"):
        assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f)
    stops = b.phase == PHASE_STOP
    c = quat_to_dcm(b.rot_vehicle_imu[stops])
    assert_array_equal(np.abs(c), np.abs(np.round(c)))  # exact 0/+-1 elements
    assert_array_equal(np.abs(np.diagonal(c, axis1=1, axis2=2)), 1.0)


def test_cycle_end_joint_bookkeeping():
    """A schedule whose cycle turns the inner joint by +360 deg: unwrapped angles keep
    growing by 2 pi per cycle while the attitude repeats."""
    s = Schedule.from_steps("spin", [
        {"axis": "+U", "angle_deg": 180.0, "rate_deg_s": 10.0, "stop_s": 2.0},
        {"axis": "+U", "angle_deg": 180.0, "rate_deg_s": 10.0, "stop_s": 2.0}])
    assert_allclose(s.end_joints, [0.0, 2 * np.pi], atol=0)
    t = np.array([1, s.cycle_ns + 1, 5 * s.cycle_ns + 1])
    st = s.state(t)
    assert_allclose(st.angles_rad[:, INNER], [0, 2 * np.pi, 10 * np.pi], atol=1e-14)
    assert_array_equal(st.rot_vehicle_imu, st.rot_vehicle_imu[[0, 0, 0]])
