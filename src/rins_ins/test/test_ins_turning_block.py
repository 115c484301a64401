"""The attitude of a turning block on a rolling vehicle: the two-sample coning terms,
with the turn boundaries (W5) and with the gimbal factored out (W6, rins_ins.wander)."""
import numpy as np
from scipy.spatial.transform import Rotation

from rins_ins.wander import factored_rotation_s, gimbal_step_s

T = 0.02                                 # 50 Hz: the effects are 8 times those at 100 Hz
W_G = np.radians(12.0) * np.array([0.0, 0.0, 1.0])     # the gimbal: 12 deg/s about z
ROLL_AMP, ROLL_W = np.radians(5.0), 2.0 * np.pi / 10.0  # the vehicle: 5 deg at 10 s about x
T_TURN = (1.0, 9.0)                      # the turn, on sample stamps
T_END = 10.0


def _gimbal_angle(t):
    return np.clip(t - T_TURN[0], 0.0, T_TURN[1] - T_TURN[0])


def _attitude(t):
    """``C_i_b(t) = exp(roll(t) x) exp(W_G angle(t))``: a rotation about a fixed axis
    (exact), then the gimbal's."""
    roll = ROLL_AMP * np.sin(ROLL_W * t)
    return Rotation.from_rotvec([roll, 0.0, 0.0]) * Rotation.from_rotvec(W_G * _gimbal_angle(t))


def _rate_b(t):
    """``omega_ib_b = exp(-W_G angle x) (roll'(t), 0, 0) + W_G`` (in the turn)."""
    g = Rotation.from_rotvec(W_G * _gimbal_angle(t))
    w = g.inv().apply([ROLL_AMP * ROLL_W * np.cos(ROLL_W * t), 0.0, 0.0])
    return w + (W_G if T_TURN[0] <= t < T_TURN[1] else 0.0)


def _increments():
    x, w = np.polynomial.legendre.leggauss(10)
    n = int(round(T_END / T))
    dth, r = np.zeros((n, 3)), np.zeros((n, 3))
    for k in range(n):
        a, b = k * T, (k + 1) * T
        ts = 0.5 * (a + b) + 0.5 * T * x
        dth[k] = 0.5 * T * sum(wi * _rate_b(ti) for ti, wi in zip(ts, w))
        r[k] = W_G * (_gimbal_angle(b) - _gimbal_angle(a))
    return dth, r


def _error_rad(mode):
    dth, r = _increments()
    q = _attitude(0.0)
    p, g = np.zeros(3), np.zeros(3)
    hist, n_hist, phi = np.zeros((2, 3)), 0, np.zeros(3)
    for k in range(len(dth)):
        a = dth[k]
        if mode == "W6":
            n_hist = factored_rotation_s(*a, *r[k], *g, hist, n_hist, phi)
            q = q * Rotation.from_rotvec(phi) * Rotation.from_rotvec(r[k])
        else:
            if mode == "W5" and k:
                p = np.array(gimbal_step_s(*p, 0.0, 0.0, 0.0, *g, *r[k])[:3])
            q = q * Rotation.from_rotvec(a + (np.cross(p, a) / 12.0 if k else 0.0))
        p, g = a, r[k]
    return float(np.linalg.norm((_attitude(T_END) * q.inv()).as_rotvec()))


def test_factored_gimbal_removes_the_in_turn_residual():
    """Plain two-sample terms: the gimbal's rate step times the roll rate gives false
    coning at the turn boundaries: 3.2e-8 rad here (measured, after 8 s of turn). W5
    (the boundaries) leaves the third-order in-turn residual, the roll rate turning in
    the block at the gimbal rate: 3.1e-9 rad. W6 (the vehicle's own rotation un-rotated
    with its rate's change and jerk, then the gimbal's exactly) is at the vehicle's own
    two-sample floor: 4.7e-12 rad. Asserted: W5 below 1/5 of the plain, W6 below 1/100
    of W5."""
    plain, w5, w6 = _error_rad("plain"), _error_rad("W5"), _error_rad("W6")
    assert w5 < 0.2 * plain
    assert w6 < 0.01 * w5
