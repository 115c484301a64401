"""The yuan16 sequence against Kim et al. (2018): turn table, Table 1, eqs. (5)-(13).

The paper's unit-function sums are written out literally below (with the typo fixes
of /work/shared/paper/README.md: eq. (6) u(t+120), u(t+255) -> u(t-120), u(t-255);
eq. (10) 380/395 -> 480/495; eq. (9) i x 60 -> i x 360). ``rot_n_imu`` (the paper's
C_b^n) at the moored site is ``rot_n_vehicle * rot_vehicle_imu`` with
``rot_n_vehicle = I``; the bias seen on nav axis a from body axis j is C[a, j].

Tolerances: the stop attitudes are exact (snapped quaternions give exact +-1/0
DCMs); the turn patterns are cos/sin of an angle of at most pi computed two ways,
so 1e-14 is a few ulps.
"""
from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from rins_common.rotation import quat_mul, quat_to_dcm
from rins_common.site import Site
from rins_common.units import DEG, NS
from rins_kinematics.schedule import PHASE_STOP, PHASE_TURN, YUAN16_AXES, yuan16

W_R = 12.0 * DEG  # the paper's w_R [rad/s]
TURN_S = 15.0

#: The issue's turn table: vehicle axis and sense of turns 1..16.
TURN_TABLE = ["+U", "+E", "-U", "-E", "-E", "-U", "+E", "+U",
              "-U", "-E", "+U", "+E", "+E", "+U", "-E", "-U"]
#: Table 1: diag(C) during stops 1..8 (stops 9..16 repeat them).
STOP_DIAG = [(1, 1, 1), (-1, -1, 1), (-1, 1, -1), (1, -1, -1),
             (1, 1, 1), (1, -1, -1), (-1, 1, -1), (-1, -1, 1)]


@pytest.fixture(scope="module")
def sched():
    return yuan16()


def rot_n_imu(sched, t_s):
    """C_b^n (N, 3, 3) at times ``t_s`` [s] (rounded to integer ns)."""
    t_ns = np.round(np.asarray(t_s) * NS).astype(np.int64)
    q = quat_mul(Site().rot_n_vehicle, sched.rot_vehicle_imu(t_ns))
    return quat_to_dcm(q)


# -- the paper's unit-function algebra ------------------------------------------------
def u(t):
    """Unit step u(t) (1 for t >= 0)."""
    return (np.asarray(t) >= 0.0).astype(float)


def units(t, terms):
    """sum(sign * u(t - delay)) for terms [(sign, delay)]."""
    return sum(s * u(t - d) for s, d in terms)


def trig(fn, t, terms):
    """sum(sign * fn(w_R (t - d)) * (u(t - d) - u(t - d - 15))): a 15 s turn window."""
    return sum(s * fn(W_R * (t - d)) * (u(t - d) - u(t - d - TURN_S)) for s, d in terms)


# eq. (5) / (8), (9): e axis, body x: unit and cosine parts repeat every 360 s.
E_X_UNIT = [(1, 0), (-1, 30), (-1, 45), (1, 120), (1, 135), (-1, 255), (-1, 270), (1, 345)]
E_X_COS = [(1, 30), (-1, 120), (1, 255), (-1, 345)]
# eq. (5) / (10): e axis, body y: sine part, 720 s period (steps 9-16 reverse the sign).
E_Y_SIN = [(-1, 30), (1, 120), (-1, 255), (1, 345), (1, 390), (-1, 480), (1, 615), (-1, 705)]
# eq. (6): n axis, body y (unit + cosine, 360 s period).
N_Y_UNIT = [(1, 0), (-1, 30), (-1, 45), (1, 75), (1, 90), (-1, 120), (-1, 135), (1, 165),
            (1, 180), (-1, 210), (-1, 225), (1, 255), (1, 270), (-1, 300), (-1, 315), (1, 345)]
N_Y_COS = [(1, 30), (-1, 75), (1, 120), (-1, 165), (1, 210), (-1, 255), (1, 300), (-1, 345)]
# eq. (6): n axis, body x (sine). The text prints +30, +120, -255 before it is cut off;
# -345 and the reversed second half follow from Table 1's rule (9-16: sine sign flips).
N_X_SIN = [(1, 30), (1, 120), (-1, 255), (-1, 345), (-1, 390), (-1, 480), (1, 615), (1, 705)]
# eq. (6): n axis, body z (sine, roll turns): not in the extracted text; same rule.
N_Z_SIN = [(-1, 75), (-1, 165), (1, 210), (1, 300), (1, 435), (1, 525), (-1, 570), (-1, 660)]
# eq. (7): u axis, body z (unit + cosine, 360 s period).
U_Z_UNIT = [(1, 0), (-1, 75), (-1, 90), (1, 165), (1, 180), (-1, 210), (-1, 225), (1, 300),
            (1, 315), (-1, 360)]
U_Z_COS = [(1, 75), (-1, 165), (1, 210), (-1, 300)]
# eq. (7): u axis, body y (sine, 720 s period).
U_Y_SIN = [(-1, 75), (1, 165), (-1, 210), (1, 300), (1, 435), (-1, 525), (1, 570), (-1, 660)]
# eq. (12): cosine part of the Gsf_xz error on the e axis, C[e, x] * omega_z / w_R.
E_GSFXZ_COS = [(1, 30), (-1, 120), (1, 255), (-1, 345), (-1, 390), (1, 480), (-1, 615),
               (1, 705)]
# eq. (13): sine part on the n axis, C[n, x] * omega_z / w_R (the text's last term, 705,
# is printed; the signs + + - - + + - - are the north-error pattern).
N_GSFXZ_SIN = [(1, 30), (1, 120), (-1, 255), (-1, 345), (1, 390), (1, 480), (-1, 615),
               (-1, 705)]


def paper_dcm(t):
    """C_b^n from eqs. (5)-(10), t in [0, 720) s: rows e, n, u; columns body x, y, z."""
    th = np.mod(t, 360.0)
    c = np.zeros((len(t), 3, 3))
    c[:, 0, 0] = units(th, E_X_UNIT) + trig(np.cos, th, E_X_COS)
    c[:, 0, 1] = trig(np.sin, t, E_Y_SIN)
    c[:, 1, 0] = trig(np.sin, t, N_X_SIN)
    c[:, 1, 1] = units(th, N_Y_UNIT) + trig(np.cos, th, N_Y_COS)
    c[:, 1, 2] = trig(np.sin, t, N_Z_SIN)
    c[:, 2, 1] = trig(np.sin, t, U_Y_SIN)
    c[:, 2, 2] = units(th, U_Z_UNIT) + trig(np.cos, th, U_Z_COS)
    return c  # C[e, z] = C[u, x] = 0: eq. (5) has no G_bz, eq. (7) no G_bx


# -- tests ----------------------------------------------------------------------------
def test_turn_table_axes_and_senses(sched):
    assert list(YUAN16_AXES) == TURN_TABLE
    assert [s.axis for s in sched.steps] == TURN_TABLE
    assert all(s.angle_deg == 180.0 for s in sched.steps)
    # independent of the compiled pieces: the rotation over one second of each turn,
    # expressed in the vehicle frame, is 12 deg about the table's axis.
    axes = {"E": [1.0, 0, 0], "N": [0, 1.0, 0], "U": [0, 0, 1.0]}
    for k, name in enumerate(TURN_TABLE, start=1):
        t0 = (45 * k - 15 + 5) * NS
        c0, c1 = quat_to_dcm(sched.rot_vehicle_imu([t0, t0 + NS]))
        r = c1 @ c0.T  # vehicle-frame rotation
        rotvec = 0.5 * np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
        expect = (1.0 if name[0] == "+" else -1.0) * np.array(axes[name[1]]) * np.sin(W_R)
        assert_allclose(rotvec, expect, atol=1e-14, err_msg=f"turn {k}")


def test_stop_attitudes_table1(sched):
    """Table 1: diag(C) of all 16 stops, off-diagonals exactly 0; 9-16 repeat 1-8."""
    for k in range(1, 17):
        t_mid = np.array([45 * (k - 1) + 0.5, 45 * (k - 1) + 15.0, 45 * k - 15 - 1e-9])
        c = rot_n_imu(sched, t_mid)
        expect = np.diag(STOP_DIAG[(k - 1) % 8]).astype(float)
        for ci in c:
            assert_array_equal(ci, expect, err_msg=f"stop {k}")
        st = sched.state(np.round(t_mid * NS).astype(np.int64))
        assert_array_equal(st.phase, PHASE_STOP)
        assert_array_equal(st.step, k)


def test_steps_9_16_reverse_1_8(sched):
    for k in range(8):
        a, b = sched.steps[k].axis, sched.steps[k + 8].axis
        assert a[1] == b[1] and a[0] != b[0], (k + 1, a, b)
    # the attitude mid-turn k+8 equals that of turn k rotated the other way: C at
    # the same time into the turn is R(-theta) C_stop instead of R(theta) C_stop.
    tau = np.linspace(0.1, 14.9, 7)
    for k in range(1, 9):
        c_a = rot_n_imu(sched, 45 * k - 15 + tau)
        c_b = rot_n_imu(sched, 45 * (k + 8) - 15 + tau)
        c_stop = np.diag(STOP_DIAG[k - 1]).astype(float)
        # R(theta) = C_a C_stop^T; the reversed turn gives R(theta)^T C_stop
        assert_allclose(c_b, np.swapaxes(c_a @ c_stop.T, 1, 2) @ c_stop, atol=1e-14)


def test_turn_k_starts_at_45k_minus_15(sched):
    p = sched.pieces
    turn_start = [int(p.start_ns[(p.step == k) & (p.phase == PHASE_TURN)][0]) for k in range(1, 17)]
    assert turn_start == [(45 * k - 15) * NS for k in range(1, 17)]
    for k in range(1, 17):
        t = (45 * k - 15) * NS
        st = sched.state(np.array([t - 1, t, 45 * k * NS - 1, 45 * k * NS]))
        assert_array_equal(st.phase, [PHASE_STOP, PHASE_TURN, PHASE_TURN, PHASE_STOP])
        assert_array_equal(st.step, [k, k, k, k % 16 + 1])
        assert_allclose(st.time_in_step_s, [30 - 1e-9, 30, 45 - 1e-9, 0], atol=1e-12)
    assert sched.cycle_ns == 720 * NS


def test_east_axis_sign_of_body_x_bias(sched):
    """The issue's pattern: + [0,30], - [45,120], + [135,255], - [270,345] (eq. 8)."""
    for lo, hi, sign in [(0, 30, 1), (45, 120, -1), (135, 255, 1), (270, 345, -1)]:
        for half in (0, 360):
            t = np.linspace(lo + half, hi + half, 301)
            c_ex = rot_n_imu(sched, t)[:, 0, 0]
            # exact at stops; within a roll turn (75-90 s, ...) the element is +-1 to
            # rounding of the quaternion product (a few ulps)
            assert_array_equal(np.sign(c_ex), sign, err_msg=f"[{lo},{hi}]+{half}")
            assert_allclose(c_ex, sign, atol=1e-15, err_msg=f"[{lo},{hi}]+{half}")


@pytest.mark.parametrize("row,col,label", [
    (0, 0, "eq5/8/9 e.x"), (0, 1, "eq5/10 e.y"), (0, 2, "eq5 e.z=0"),
    (1, 0, "eq6 n.x"), (1, 1, "eq6 n.y"), (1, 2, "eq6 n.z"),
    (2, 0, "eq7 u.x=0"), (2, 1, "eq7 u.y"), (2, 2, "eq7 u.z")])
def test_unit_and_trig_patterns_eqs_5_to_10(sched, row, col, label):
    """Every element of C_b^n over two cycles against the paper's unit-function sums."""
    t = np.concatenate([np.arange(0.0, 720.0, 0.125), 45.0 * np.arange(17) - 15.0 + 720.0])
    t = t[t >= 0]
    c = rot_n_imu(sched, t)
    t_cycle = np.mod(t, 720.0)
    expect = paper_dcm(t_cycle)
    assert_allclose(c[:, row, col], expect[:, row, col], atol=1e-14, err_msg=label)


def test_turn_trig_matches_cos_sin_wR_t(sched):
    """During turn 1 (+U from A): C = [[cos, -sin, 0], [sin, cos, 0], [0, 0, 1]] (Table 1)."""
    tau = np.linspace(0.0, 15.0, 61)
    c = rot_n_imu(sched, 30.0 + tau)
    cw, sw = np.cos(W_R * tau), np.sin(W_R * tau)
    assert_allclose(c[:, 0, 0], cw, atol=1e-14)
    assert_allclose(c[:, 0, 1], -sw, atol=1e-14)
    assert_allclose(c[:, 1, 0], sw, atol=1e-14)
    assert_allclose(c[:, 1, 1], cw, atol=1e-14)
    assert_allclose(c[:, 2, 2], 1.0, atol=1e-15)


def test_gsf_xz_patterns_eqs_12_13(sched):
    """Gyro x reads Gsf_xz * omega_z; seen on e and n: C[e|n, x] omega_z = w_R u_ce, w_R u_sn."""
    t = np.arange(0.0, 720.0, 0.0625)
    st = sched.state(np.round(t * NS).astype(np.int64))
    c = quat_to_dcm(st.rot_vehicle_imu)
    omega_z = st.omega_vi_i[:, 2]   # the moored vehicle does not rotate relative to n
    assert_allclose(c[:, 0, 0] * omega_z / W_R, trig(np.cos, t, E_GSFXZ_COS), atol=1e-14)
    assert_allclose(c[:, 1, 0] * omega_z / W_R, trig(np.sin, t, N_GSFXZ_SIN), atol=1e-14)


def test_gsf_xz_north_error_per_yaw_turn(sched):
    """Integral over each yaw turn of C[n, x] omega_z: +2 +2 -2 -2 +2 +2 -2 -2 (rad).

    Theory: w_R * integral_0^15 sin(w_R tau) dtau = 1 - cos(pi) = 2. The integrand is
    smooth within a turn; 20-node Gauss-Legendre is exact to rounding for it.
    """
    x, w = np.polynomial.legendre.leggauss(20)
    p = sched.pieces
    got = []
    for k in range(1, 17):
        if sched.steps[k - 1].axis[1] != "U":
            continue
        (i,) = np.flatnonzero((p.step == k) & (p.phase == PHASE_TURN))
        dur = (p.end_ns[i] - p.start_ns[i]) / NS
        tau = 0.5 * dur * (x + 1.0)
        theta, rate, q = sched.eval_pieces(np.full(tau.shape, i), tau)
        c = quat_to_dcm(q)
        omega_z = p.axis_i[i, 2] * rate
        got.append(0.5 * dur * np.sum(w * c[:, 1, 0] * omega_z))
    assert_allclose(got, [2, 2, -2, -2, 2, 2, -2, -2], atol=1e-13)
