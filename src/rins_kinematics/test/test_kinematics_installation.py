"""The real gimbal geometry (rins_kinematics.installation): schedule, linear term, truth.

Independent references: the direct product ``C_base Rx(o) R(u, i) C_mount`` of the joint
angles (eq. 1) for the attitude; its angular rate from the joint rates,
``C_mount^T (R(u, i)^T x o' + u i')``; ``scipy.integrate.quad`` of the integrand composed
from those for the truth increments; the exact rotation ``Q_true Q_nominal^T`` for the
first-order term.
"""
import numpy as np
import pytest
from scipy import integrate

from rins_common.errors import UserError
from rins_common.rotation import (
    quat_conj,
    quat_from_axis_angle,
    quat_mul,
    quat_rotate,
    quat_to_dcm,
    quat_to_rotvec,
)
from rins_common.site import Site
from rins_common.timing import sample_times_ns
from rins_common.units import ARCSEC, NS
from rins_kinematics import installation as inst_mod
from rins_kinematics.installation import Installation, true_schedule
from rins_kinematics.schedule import INNER, OUTER, builtin, none, yuan16
from rins_kinematics.truth import Truth, VehicleTruth, earth_rate_vehicle, specific_force_vehicle
from rins_kinematics.vehicle import Vehicle, VehicleConfig

SITE = Site(36.0, 127.0, 0.0)
#: Each term alone and all together, arcsec (tens of arcsec: a poor installation).
TERMS = {
    "nonorthogonality": Installation.from_arcsec(30.0),
    "base": Installation.from_arcsec(0.0, [10.0, -20.0, 15.0]),
    "mounting": Installation.from_arcsec(0.0, [0.0] * 3, [25.0, -12.0, 40.0]),
    "all": Installation.from_arcsec(30.0, [10.0, -20.0, 15.0], [25.0, -12.0, 40.0]),
}
SCHEDULES = {
    "yuan16": yuan16, "yuan16-accel": lambda: yuan16(accel_deg_s2=6.0),
    "single4": lambda: builtin("single4"), "dual8": lambda: builtin("dual8"),
    "yuan16-improved": lambda: builtin("yuan16-improved"), "none": none,
}


def _joint_state(sched, t_s):
    """Joint angles and rates (2,) of the nominal schedule at a float time [s]."""
    t_ns = int(np.floor(t_s * NS))
    cycle, idx, tau = sched.locate(np.array([t_ns]))
    tau = tau + (t_s * NS - t_ns) / NS
    theta, rate, _ = sched.eval_pieces(idx, tau)
    p, k = sched.pieces, idx[0]
    angles = p.joints0[k] + cycle[0] * sched.end_joints
    angles[p.joint[k]] += p.joint_sign[k] * theta[0]
    rates = np.zeros(2)
    rates[p.joint[k]] = p.joint_sign[k] * rate[0]
    return angles, rates


def _omega_vb_b(inst, angles, rates):
    """The block's rate relative to the vehicle in block axes, from eq. (1) (N, 3)."""
    u = inst.inner_axis_outer
    q_i = quat_from_axis_angle(u, angles[:, INNER])
    x_in_inner = quat_rotate(quat_conj(q_i), np.array([1.0, 0.0, 0.0]))
    w_inner = x_in_inner * rates[:, OUTER, None] + u * rates[:, INNER, None]
    return quat_rotate(quat_conj(inst.q_mount), w_inner)


@pytest.mark.parametrize("name", list(SCHEDULES))
@pytest.mark.parametrize("term", list(TERMS))
def test_true_schedule_is_the_direct_product(name, term):
    """At random times over three cycles: rot_vehicle_imu of the true schedule equals
    C_base Rx(o) R(u, i) C_mount of its joint angles (1e-12, rounding of a few products),
    its omega_vi_i the rate of that product (1e-12 rad/s at 0.2 rad/s), the joint angles
    are the nominal ones."""
    sched = SCHEDULES[name]()
    inst = TERMS[term]
    ts = true_schedule(sched, inst)
    rng = np.random.default_rng(7)
    t = np.sort(rng.integers(0, 3 * max(sched.cycle_ns, NS), 3000))
    nominal, real = sched.state(t), ts.state(t)
    np.testing.assert_array_equal(real.angles_rad, nominal.angles_rad)
    direct = inst_mod.rot_vehicle_imu(nominal.angles_rad, inst)
    np.testing.assert_allclose(quat_to_dcm(real.rot_vehicle_imu), quat_to_dcm(direct),
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose(real.omega_vi_i,
                               _omega_vb_b(inst, nominal.angles_rad, nominal.rates_rad_s),
                               rtol=0, atol=1e-12)


def test_nominal_geometry_is_the_schedule_itself():
    """All angles 0: the schedule object itself (so every result is bit for bit)."""
    sched = yuan16()
    assert Installation.from_arcsec().nominal
    assert true_schedule(sched, Installation.from_arcsec(0.0, [0, 0, 0], [0, 0, 0])) is sched


def test_simultaneous_two_axis_turns_are_refused():
    with pytest.raises(UserError, match="turntable.geometry.*dual-continuous"):
        true_schedule(builtin("dual-continuous"), TERMS["base"])


@pytest.mark.parametrize("term", list(TERMS))
def test_linear_term_is_the_first_order_rotation(term):
    """attitude_error_vehicle against the exact rotation vector of Q_true Q_nominal^T at
    random joint angles: the residual is of second order (it falls 4x when the angles
    halve) and below |angle|^2; the base or the mounting term alone is exact, to rounding
    (``phi_v = b`` is the rotation itself, ``Q C_mount Q^T`` the rotation by ``Q m``)."""
    rng = np.random.default_rng(3)
    angles = rng.uniform(-2 * np.pi, 2 * np.pi, (500, 2))
    q_nom = quat_mul(quat_from_axis_angle(np.array([1.0, 0, 0]), angles[:, 0]),
                     quat_from_axis_angle(np.array([0, 0, 1.0]), angles[:, 1]))

    def residual(inst):
        exact = quat_to_rotvec(quat_mul(inst_mod.rot_vehicle_imu(angles, inst),
                                        quat_conj(q_nom)))
        return np.max(np.abs(exact - inst_mod.attitude_error_vehicle(angles, inst)))

    inst = TERMS[term]
    half = Installation(inst.nonorthogonality_rad / 2,
                        tuple(x / 2 for x in inst.base_rotvec_rad),
                        tuple(x / 2 for x in inst.mount_rotvec_rad))
    size = 100.0 * ARCSEC
    r1, r2 = residual(inst), residual(half)
    assert r1 < size ** 2
    assert r1 < 1e-15 if term in ("base", "mounting") else 3.5 < r1 / r2 < 4.5
    assert np.max(np.abs(inst_mod.attitude_error_vehicle(angles, inst))) > 10.0 * ARCSEC


def _integrand(inst, sched, t_s, w_v, f_v, comp):
    """omega_ib_b, f_b at one time from eq. (1) and its rate (no schedule pieces)."""
    angles, rates = _joint_state(sched, t_s)
    q = inst_mod.rot_vehicle_imu(angles[None, :], inst)
    w_v, f_v = (np.atleast_2d(x) for x in (w_v(t_s), f_v(t_s)))
    w_b = quat_rotate(quat_conj(q), w_v)[0] + _omega_vb_b(inst, angles[None], rates[None])[0]
    f_b = quat_rotate(quat_conj(q), f_v)[0]
    return (w_b if comp < 3 else f_b)[comp % 3]


def _quad(inst, sched, a, b, w_v, f_v, vehicle=None):
    """Integral over [a, b] [s] of the integrand, split at the breakpoints, (6,)."""
    cuts = sched.breakpoints(int(a * NS), int(b * NS)) / NS
    if vehicle is not None:
        cuts = np.concatenate([cuts, vehicle.breakpoints(int(a * NS), int(b * NS)) / NS])
    edges = [a, *sorted(x for x in cuts if a < x < b), b]
    ref = np.zeros(6)
    for c in range(6):
        for lo, hi in zip(edges[:-1], edges[1:]):
            ref[c] += integrate.quad(lambda s, c=c: _integrand(inst, sched, s, w_v, f_v, c),
                                     lo, hi, epsabs=1e-16, epsrel=1e-13, limit=200)[0]
    return ref


@pytest.mark.parametrize("accel", [None, 6.0])
@pytest.mark.parametrize("rate_hz,k0", [(100.0, 1495), (100.0, 2000), (10.0, 148), (1.0, 45)])
def test_moored_truth_matches_quadrature(accel, rate_hz, k0):
    """Truth of the true schedule (closed forms, Gauss-Legendre for accelerating turns)
    against quad of the independent integrand: 1e-12 rad, 1e-10 m/s (the issue's bounds),
    in a stop, across a turn start, inside a turn and over several pieces at 1 Hz."""
    sched = yuan16(accel_deg_s2=accel)
    inst = TERMS["all"]
    t = sample_times_ns(rate_hz, k0, k0 + 3)
    dth, dv = Truth(true_schedule(sched, inst), SITE).increments(t)
    w_v, f_v = earth_rate_vehicle(SITE), specific_force_vehicle(SITE)
    for i in range(2):
        ref = _quad(inst, sched, t[i] / NS, t[i + 1] / NS, lambda s: w_v, lambda s: f_v)
        np.testing.assert_allclose(dth[i], ref[:3], rtol=0, atol=1e-12)
        np.testing.assert_allclose(dv[i], ref[3:], rtol=0, atol=1e-10)


@pytest.mark.parametrize("rate_hz,k0", [(100.0, 1495), (10.0, 148)])
def test_vehicle_truth_matches_quadrature(rate_hz, k0):
    """VehicleTruth (a ship in a rough sea) of the true schedule against quad."""
    v = Vehicle(VehicleConfig.from_dict(dict(motion="transit", heading_deg=40.0,
                                             sea_state="rough")), SITE)
    sched, inst = yuan16(), TERMS["all"]
    t = sample_times_ns(rate_hz, k0, k0 + 3)
    dth, dv = VehicleTruth(true_schedule(sched, inst), v).increments(t)

    def kin(s, k):
        return v.kinematics(np.array([s]))[k][0]
    for i in range(2):
        ref = _quad(inst, sched, t[i] / NS, t[i + 1] / NS, lambda s: kin(s, 2),
                    lambda s: kin(s, 3), v)
        np.testing.assert_allclose(dth[i], ref[:3], rtol=0, atol=1e-12)
        np.testing.assert_allclose(dv[i], ref[3:], rtol=0, atol=1e-10)
