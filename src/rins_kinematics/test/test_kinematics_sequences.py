"""The built-in rotation sequences beside yuan16 and none, each against its defining
property (docs/gimbal.md, "Built-in sequences"), and simultaneous two-axis steps."""
from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import quad

from rins_common.errors import UserError
from rins_common.rotation import quat_conj, quat_from_axis_angle, quat_mul, quat_rotate, quat_to_dcm
from rins_common.units import DEG, NS
from rins_kinematics import schedule as S
from rins_kinematics.two_axis import two_axis_increments

X = np.array([1.0, 0.0, 0.0])
Z = np.array([0.0, 0.0, 1.0])
ROTATING = [n for n in S.BUILTIN if n != "none"]


def joints_to_quat(angles):
    """rot_vehicle_imu = Rx(outer) Rz(inner), composed independently of the pieces."""
    return quat_mul(quat_from_axis_angle(X, angles[:, S.OUTER]),
                    quat_from_axis_angle(Z, angles[:, S.INNER]))


def cycle_mean_dcm(s: S.Schedule, dt_ns: int = 5_000_000) -> np.ndarray:
    """Time mean of rot_vehicle_imu (as a DCM) over one cycle, midpoint rule on a grid
    that every piece boundary lies on (boundaries are whole ms in every built-in), so the
    error is the midpoint rule's h^2/24 |theta''| on smooth pieces: < 1e-6 at 5 ms."""
    assert s.cycle_ns % dt_ns == 0
    t = np.arange(dt_ns // 2, s.cycle_ns, dt_ns)
    return quat_to_dcm(s.rot_vehicle_imu(t)).mean(axis=0)


@pytest.mark.parametrize("name", ROTATING)
def test_every_builtin_closes_its_cycle(name):
    s = S.builtin(name)
    assert_allclose(s.end_q, [0, 0, 0, 1], atol=1e-15)
    assert_allclose(np.mod(s.end_joints / (2 * np.pi) + 0.5, 1.0) - 0.5, 0.0, atol=1e-12)
    q_end = s.rot_vehicle_imu([s.cycle_ns, 2 * s.cycle_ns])
    assert_allclose(np.abs(q_end[:, 3]), 1.0, atol=1e-15)
    assert S.loads(s.to_yaml()) == s          # every built-in is expressible as a file


@pytest.mark.parametrize("name", ["yuan16", "yuan16-improved", "dual8", "dual-continuous"])
def test_dual_axis_schemes_average_every_body_vector_away(name):
    """Two-axis modulation: the cycle mean of C_b^n is zero, so a constant error of any
    body axis averages out (to the midpoint rule's 1e-6)."""
    assert_allclose(cycle_mean_dcm(S.builtin(name)), 0.0, atol=1e-6)


@pytest.mark.parametrize("name", ["single4", "single-continuous"])
def test_single_axis_schemes_leave_the_rotation_axis(name):
    """About U only: x and y are modulated away, z (along the rotation axis) is not:
    mean C = diag(0, 0, 1) exactly the single-axis property."""
    assert_allclose(cycle_mean_dcm(S.builtin(name)), np.diag([0.0, 0.0, 1.0]), atol=1e-6)


def test_yuan16_improved_is_yuan16_with_the_second_half_swapped_in_pairs():
    y, imp = S.yuan16(), S.builtin("yuan16-improved")
    assert [st.label for st in imp.steps] == [str(k) for k in S.YUAN16_IMPROVED_ORDER]
    assert imp.steps[:8] == y.steps[:8]
    moves_y, moves_i = S._joint_moves(y), S._joint_moves(imp)
    assert moves_i == [moves_y[k - 1] for k in S.YUAN16_IMPROVED_ORDER]
    # every joint turns by 0 net over the cycle, and every turn is exactly 180 deg
    assert_allclose(imp.end_joints, 0.0, atol=1e-12)
    assert all(abs(st.angle_deg) == 180.0 for st in imp.steps)
    assert imp.cycle_s == y.cycle_s == 720.0


def test_single4_positions():
    s = S.builtin("single4")
    rows = s.step_table()
    assert [r["angle_deg"] for r in rows] == [180.0, 180.0, -180.0, -180.0]
    assert [r["inner_deg"] for r in rows] == [180.0, 360.0, 180.0, 0.0]
    assert {r["joint"] for r in rows} == {"rins_inner"}
    assert [r["diag_stop"] for r in rows] == [(1.0, 1.0, 1.0), (-1.0, -1.0, 1.0)] * 2
    assert s.cycle_s == 4 * (30.0 + 15.0)


def test_single_continuous_reverses_every_revolution():
    s = S.builtin("single-continuous")
    assert s.cycle_s == 60.0                           # 2 x 360 deg at 12 deg/s
    g = s.state(np.arange(0, 120) * NS // 2)
    rate = g.rates_rad_s[:, S.INNER]
    assert_allclose(np.abs(rate), 12 * DEG, rtol=1e-15)           # never stops
    assert np.all(g.rates_rad_s[:, S.OUTER] == 0.0)
    assert_allclose(np.sign(rate), np.where((g.t_ns % (60 * NS)) < 30 * NS, 1.0, -1.0))
    assert_allclose(s.state([30 * NS - 1]).angles_rad[0, S.INNER], 2 * np.pi, atol=1e-9)


def test_dual8_is_yuan16s_first_half():
    d, y = S.builtin("dual8"), S.yuan16()
    assert d.steps == y.steps[:8]
    assert [r["diag_stop"] for r in d.step_table()] == [r["diag_stop"] for r in
                                                         y.step_table()[:8]]


# -- simultaneous two-axis steps (dual-continuous) ----------------------------------------
def test_dual_continuous_both_joints_turn_at_once():
    s = S.builtin("dual-continuous")
    t = np.arange(0, 60_000, 7) * 1_000_000
    g = s.state(t)
    assert np.all(np.abs(g.rates_rad_s[:, S.OUTER]) > 0) and np.all(
        np.abs(g.rates_rad_s[:, S.INNER]) > 0)
    assert_allclose(g.rates_rad_s[:, S.INNER], 2.0 * g.rates_rad_s[:, S.OUTER], rtol=1e-15)
    # the attitude is Rx(outer) Rz(inner) of the reported joints
    q = joints_to_quat(g.angles_rad)
    dots = np.abs(np.sum(q * g.rot_vehicle_imu, axis=1))
    assert_allclose(dots, 1.0, atol=1e-14)


def test_dual_continuous_rate_is_the_derivative_of_the_attitude():
    """omega_vi_i against a central difference of rot_vehicle_imu (h = 1 us: the
    difference error is rate^3 h^2 / 6 ~ 1e-14 rad/s)."""
    s = S.builtin("dual-continuous")
    t = np.array([1, 7, 13, 29, 31, 44, 59]) * NS + 123_457
    h = 1000
    dq = quat_mul(quat_conj(s.rot_vehicle_imu(t - h)), s.rot_vehicle_imu(t + h))
    w_fd = 2.0 * dq[:, :3] * np.sign(dq[:, 3:]) / (2 * h / NS)
    assert_allclose(s.state(t).omega_vi_i, w_fd, atol=1e-9)


def test_dual_continuous_relative_rotation_inside_a_piece():
    s = S.builtin("dual-continuous")
    t0, t1 = np.array([3 * NS]), np.array([3 * NS + 10_000_000])
    want = quat_mul(quat_conj(s.rot_vehicle_imu(t0)), s.rot_vehicle_imu(t1))
    assert_allclose(np.abs(np.sum(want * s.relative_rotation(t0, t1), axis=1)), 1.0,
                    atol=1e-15)


def test_two_axis_increments_against_scipy_quad():
    """The Earth-rate, gimbal-rate and gravity integrals over 10 ms intervals inside the
    two-axis turn, against scipy.quad of an integrand composed from the joint angles."""
    s = S.builtin("dual-continuous")
    w_v = np.array([0.0, 5.9e-5, 4.3e-5])
    f_v = np.array([0.0, 0.0, 9.8])
    starts = np.array([0.0, 11.37, 29.99])
    T = np.full(3, 0.01)
    _, idx, tau = s.locate((starts * NS).astype(np.int64))
    dth, dv = two_axis_increments(s, idx, tau, T, w_v, f_v)

    def integrand(t, vec, j):
        g = s.state([int(round(t * NS))])
        q = joints_to_quat(g.angles_rad)[0]
        body = quat_rotate(quat_conj(q), vec)
        return (body + (g.omega_vi_i[0] if vec is w_v else 0.0))[j]

    for k, t0 in enumerate(starts):
        for j in range(3):
            want_w = quad(integrand, t0, t0 + T[k], args=(w_v, j), epsabs=1e-16)[0]
            want_f = quad(integrand, t0, t0 + T[k], args=(f_v, j), epsabs=1e-14)[0]
            assert dth[k, j] == pytest.approx(want_w, abs=1e-12)   # ns rounding of t
            assert dv[k, j] == pytest.approx(want_f, abs=1e-9)


def test_inner_angle_only_on_outer_steps():
    text = ("steps:\n  - {axis: +U, angle_deg: 360, rate_deg_s: 12, stop_s: 0, "
            "inner_angle_deg: 720}\n")
    with pytest.raises(UserError, match=r"steps\[0\]\.inner_angle_deg: 720.0 is not allowed"):
        S.loads(text, where="f.yaml")


def test_two_axis_step_that_does_not_close_is_rejected():
    text = ("steps:\n  - {axis: +E, angle_deg: 360, rate_deg_s: 12, stop_s: 0, "
            "inner_angle_deg: 90}\n")
    with pytest.raises(UserError, match="back to its start attitude"):
        S.loads(text, where="f.yaml")


def test_unknown_builtin_names_the_allowed():
    with pytest.raises(UserError) as err:
        S.builtin("dual9")
    for n in S.BUILTIN:
        assert n in str(err.value)


def test_two_axis_truth_sums_to_the_quadrature_and_leaves_other_schedules_alone():
    """TwoAxisTruth over 100 Hz samples of the first 2 s equals one two_axis_increments
    call over [0, 2 s] (additivity of the exact integral: to 1e-15 rad); for a schedule
    without two-axis turns truth_for is the plain Truth."""
    from rins_common.site import Site
    from rins_kinematics.truth import Truth, earth_rate_vehicle, specific_force_vehicle
    from rins_kinematics.two_axis import TwoAxisTruth, truth_for

    site = Site(latitude_deg=36.0, longitude_deg=127.0, height_m=0.0)
    s = S.builtin("dual-continuous")
    tr = truth_for(s, site)
    assert isinstance(tr, TwoAxisTruth)
    assert type(truth_for(S.yuan16(), site)) is Truth
    dth, dv = tr.increments(np.arange(0, 201) * 10_000_000)
    assert np.all(np.isfinite(dth)) and np.all(np.isfinite(dv))
    _, idx, tau = s.locate(np.array([0]))
    want_th, want_v = two_axis_increments(s, idx, tau, np.array([2.0]),
                                          earth_rate_vehicle(site), specific_force_vehicle(site))
    assert_allclose(dth.sum(axis=0), want_th[0], atol=1e-15)
    assert_allclose(dv.sum(axis=0), want_v[0], atol=1e-13)
