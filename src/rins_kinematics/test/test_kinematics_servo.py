"""The servo schedule (rins_kinematics.servo) and the exact truth of its motion.

The reference here is composed independently of the servo module: the commanded joint
angles (the nominal schedule, tested elsewhere), the model's definition (each turn ends at
commanded + its offset, covering the rest of its angle with the commanded profile scaled;
the ripple ``A (cos phi - cos(2 pi n u + phi))`` added), and the gimbal ``Rx(outer) Rz(inner)``
built from those angles; the truths are held to ``scipy.integrate.quad`` of that.
"""
import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import integrate

from rins_common.errors import UserError
from rins_common.rotation import quat_from_axis_angle, quat_mul, quat_to_dcm
from rins_common.site import Site
from rins_common.timing import sample_times_ns
from rins_common.units import ARCSEC, DEG, NS
from rins_kinematics.schedule import PHASE_TURN, builtin, none, yuan16
from rins_kinematics.servo import ServoSchedule, servo_schedule, settling_offsets
from rins_kinematics.truth import Truth, VehicleTruth, earth_rate_vehicle, specific_force_vehicle
from rins_kinematics.vehicle import Vehicle, VehicleConfig

SITE = Site(36.0, 127.0, 0.0)
X, Z = np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])
#: settling 20 arcsec 1-sigma (seed 3), ripple 2 % x 3 per turn at phase 40 deg
SETTLING, RIPPLE, CYCLES, PHASE = 20.0 * ARCSEC, 0.02, 3, 40.0 * DEG


def _servo(cmd=None, settling=SETTLING, ripple=RIPPLE, cycles=CYCLES):
    cmd = cmd or yuan16()
    e = settling_offsets(len(cmd.steps), settling, 3)
    return cmd, e, servo_schedule(cmd, e, ripple, cycles, PHASE)


class Reference:
    """The model's joint angles and rates at a float time, from its definition."""

    def __init__(self, cmd, e, ripple=RIPPLE, cycles=CYCLES):
        self.cmd, self.e, self.ripple, self.cycles = cmd, e, ripple, cycles
        self.turns = []
        for row in cmd.step_table():
            a0 = cmd.state([int(round(row["turn_start_s"] * NS))]).angles_rad[0]
            a1 = cmd.state([int(round(row["turn_end_s"] * NS)) - 1]).angles_rad[0]
            j = 0 if row["joint"] == "rins_outer" else 1
            self.turns.append((row["turn_start_s"], row["turn_end_s"], j,
                               a0, a0[j] + np.round((a1[j] - a0[j]) / np.pi) * np.pi))
        last = {j: k for k, (_, _, j, _, _) in enumerate(self.turns)}
        self.held0 = np.array([e[last[j]] if j in last else 0.0 for j in (0, 1)])

    def _cmd(self, t_s):
        t_ns = int(np.floor(t_s * NS))
        _, idx, tau = self.cmd.locate(np.array([t_ns]))
        tau = tau + (t_s * NS - t_ns) / NS
        theta, rate, _ = self.cmd.eval_pieces(idx, tau)
        p = self.cmd.pieces
        i = idx[0]
        a = p.joints0[i].copy()
        r = np.zeros(2)
        a[p.joint[i]] += p.joint_sign[i] * theta[0]
        r[p.joint[i]] = p.joint_sign[i] * rate[0]
        return a, r

    def angles_rates(self, t_s):
        """Actual joint angles and rates (2,) at ``t_s`` within the first cycle."""
        a, r = self._cmd(t_s)
        held = self.held0.copy()
        for k, (ts, te, j, a0, a1) in enumerate(self.turns):
            if t_s < ts:
                break
            if t_s < te:        # in turn k: scaled profile plus the ripple
                start = a0[j] + held[j]
                scale = (a1 + self.e[k] - start) / (a1 - a0[j])
                T = te - ts
                w = 2 * np.pi * self.cycles / T
                cruise = np.max(np.abs([self._cmd(ts + f * T)[1][j] for f in (0.25, 0.5, 0.75)]))
                amp = self.ripple * cruise * abs(scale) / w
                sgn = np.sign(a1 - a0[j])
                arg = w * (t_s - ts) + PHASE
                out, rate = a + held, r * scale
                out[j] = start + (a[j] - a0[j]) * scale + sgn * amp * (np.cos(PHASE) - np.cos(arg))
                rate[j] += sgn * amp * w * np.sin(arg)
                return out, rate
            held[j] = self.e[k]
        return a + held, r

    def attitude(self, t_s):
        a, _ = self.angles_rates(t_s)
        return quat_mul(quat_from_axis_angle(X, a[0]), quat_from_axis_angle(Z, a[1]))

    def integrand(self, t_s, w_v, f_v):
        """omega_ib_b, f_b (6,) of the moored block."""
        a, r = self.angles_rates(t_s)
        c_vb = quat_to_dcm(self.attitude(t_s))
        w_vb_b = np.array([np.cos(a[1]) * r[0], -np.sin(a[1]) * r[0], r[1]])
        return np.concatenate([c_vb.T @ w_v + w_vb_b, c_vb.T @ f_v])


def test_nothing_to_apply_is_the_schedule_itself():
    """Every term zero, or the gimbal held (no turns): the same object, so every result is
    the nominal one bit for bit."""
    s = yuan16()
    assert servo_schedule(s) is s
    assert servo_schedule(s, np.zeros(16), 0.0) is s
    held = none()
    assert servo_schedule(held, settling_offsets(0, SETTLING, 1), RIPPLE, CYCLES) is held
    assert isinstance(_servo()[2], ServoSchedule)


def test_stop_angles_are_commanded_plus_offsets():
    """At every stop the joint of the previous turn sits at commanded + that turn's offset,
    the other joint at its own last offset; the same in the third cycle."""
    cmd, e, s = _servo()
    p = cmd.pieces
    for cycle in (0, 2):
        for k in range(16):
            stop = np.flatnonzero((p.step == k + 1) & (p.phase != PHASE_TURN))[0]
            t = cycle * cmd.cycle_ns + (int(p.start_ns[stop]) + int(p.end_ns[stop])) // 2
            d = s.state([t]).angles_rad[0] - cmd.state([t]).angles_rad[0]
            j_prev = p.joint[np.flatnonzero(p.step == (k - 1) % 16 + 1)[-1]]
            assert abs(d[j_prev] - e[(k - 1) % 16]) < 1e-13
    assert np.max(np.abs(e)) > 10 * ARCSEC         # the draw is not trivially small


@pytest.mark.parametrize("accel", [None, 6.0])
def test_timing_kept_turn_ends_exact_and_continuous(accel):
    """Same pieces' timing; at every piece boundary the attitude and the joint angles are
    continuous (1 ns apart: < rate 1e-9 + rounding); each turn ends at commanded + offset."""
    cmd, e, s = _servo(yuan16(accel_deg_s2=accel))
    assert np.array_equal(s.pieces.start_ns, cmd.pieces.start_ns)
    assert np.array_equal(s.pieces.end_ns, cmd.pieces.end_ns)
    b = np.concatenate([cmd.pieces.start_ns[1:], [cmd.cycle_ns]]) + cmd.cycle_ns
    before, after = s.state(b - 1), s.state(b)
    assert np.max(np.abs(after.angles_rad - before.angles_rad)) < 1e-9
    dq = np.abs(np.sum(after.rot_vehicle_imu * before.rot_vehicle_imu, axis=1))
    assert np.max(np.abs(dq - 1.0)) < 1e-15
    for k, row in enumerate(cmd.step_table()):
        t_end = int(round(row["turn_end_s"] * NS))
        j = 0 if row["joint"] == "rins_outer" else 1
        assert abs(s.state([t_end]).angles_rad[0, j] - cmd.state([t_end]).angles_rad[0, j]
                   - e[k]) < 1e-13


def test_angles_rates_and_attitude_against_the_definition():
    """Joint angles, rates and rot_vehicle_imu = Rx(outer) Rz(inner) at random times of
    the first cycle, against the model's definition (Reference)."""
    cmd, e, s = _servo(yuan16(accel_deg_s2=6.0))
    ref = Reference(cmd, e)
    t = np.sort(np.random.default_rng(5).integers(0, cmd.cycle_ns, 300))
    st = s.state(t)
    for i, ti in enumerate(t):
        a, r = ref.angles_rates(ti / NS)
        assert_allclose(st.angles_rad[i], a, rtol=0, atol=1e-13)
        assert_allclose(st.rates_rad_s[i], r, rtol=0, atol=1e-13)
        assert abs(abs(np.dot(st.rot_vehicle_imu[i], ref.attitude(ti / NS))) - 1.0) < 1e-15


def test_constant_rate_turn_carries_the_ripple():
    """A constant-rate turn's rate is rate (1 + r sin(2 pi n u + phase)) (scaled rate)."""
    cmd, e, s = _servo(settling=0.0)
    row = cmd.step_table()[0]
    ts, te = row["turn_start_s"], row["turn_end_s"]
    u = np.linspace(0.01, 0.99, 50)
    st = s.state(np.round((ts + u * (te - ts)) * NS).astype(np.int64))
    want = 12.0 * DEG * (1.0 + RIPPLE * np.sin(2 * np.pi * CYCLES * u + PHASE))
    assert_allclose(np.abs(st.rates_rad_s[:, 1]), want, rtol=0, atol=1e-12)


def test_two_axis_turns_and_bad_cycles_are_refused():
    with pytest.raises(UserError, match="settling_arcsec.*dual-continuous"):
        servo_schedule(builtin("dual-continuous"), np.full(2, 1e-5))
    with pytest.raises(UserError, match="ripple_cycles_per_turn"):
        servo_schedule(yuan16(), None, 0.01, 0)


def _quad_ref(ref, t, w_v, f_v):
    """quad of the reference integrand over [t0, t1] split at the schedule's breakpoints."""
    a, b = t[0] / NS, t[1] / NS
    cuts = ref.cmd.breakpoints(int(t[0]), int(t[1])) / NS
    edges = [a, *cuts, b]
    out = np.zeros(6)
    for c in range(6):
        for lo, hi in zip(edges[:-1], edges[1:]):
            out[c] += integrate.quad(lambda x, c=c: ref.integrand(x, w_v, f_v)[c], lo, hi,
                                     epsabs=1e-16, epsrel=1e-13, limit=200)[0]
    return out


@pytest.mark.parametrize("accel,cycles", [(None, CYCLES), (6.0, CYCLES), (None, 40)])
@pytest.mark.parametrize("rate_hz,k0", [(100.0, 1495), (100.0, 1700), (100.0, 2999),
                                        (1.0, 44), (1.0, 52)])
def test_moored_truth_matches_quadrature(accel, cycles, rate_hz, k0):
    """Truth of the servo schedule (settling and ripple) against quad of the reference: in a
    stop, across a turn start (15 s), inside a turn, across a turn end (30 s), and 1 s
    intervals (several panels; 40 ripple cycles per turn: 17 rad/s, 3 ripple panels), to
    the issue's 1e-12 rad and 1e-10 m/s."""
    cmd, e, s = _servo(yuan16(accel_deg_s2=accel), cycles=cycles)
    ref = Reference(cmd, e, cycles=cycles)
    t = sample_times_ns(rate_hz, k0, k0 + 3)
    dth, dv = Truth(s, SITE).increments(t)
    w_v, f_v = earth_rate_vehicle(SITE), specific_force_vehicle(SITE)
    for i in range(2):
        want = _quad_ref(ref, t[i:i + 2], w_v, f_v)
        assert_allclose(dth[i], want[:3], rtol=0, atol=1e-12)
        assert_allclose(dv[i], want[3:], rtol=0, atol=1e-10)


def test_cycle_table_is_keyed_by_the_servo_pieces():
    """The one-cycle table of the servo truth is not the nominal one (same steps, other
    pieces) and reads back the direct increments bit for bit."""
    cmd, _, s = _servo()
    t = sample_times_ns(100.0, 72_000 + 3100, 72_000 + 3200)      # in turn 1
    nominal = Truth(cmd, SITE)
    nominal.cache_cycle(100.0)
    servo = Truth(s, SITE)
    servo.cache_cycle(100.0)
    direct = Truth(s, SITE).increments(t)
    assert np.array_equal(servo.increments(t)[0], direct[0])
    assert np.max(np.abs(servo.increments(t)[0] - nominal.increments(t)[0])) > 1e-6


def test_vehicle_truth_with_servo_terms_matches_the_moored_truth():
    """VehicleTruth's compiled kernel (its own ripple code) against the moored Truth of the
    same servo schedule, moored without sea: the same integrals (1e-15 rad, 1e-13 m/s
    over 0.01 s)."""
    _, _, s = _servo(yuan16(accel_deg_s2=6.0))
    v = Vehicle(VehicleConfig.from_dict({"motion": "moored", "sea_state": "none"}), SITE)
    t = sample_times_ns(100.0, 0, 7_201)
    dth, dv = VehicleTruth(s, v).increments(t)
    dth0, dv0 = Truth(s, SITE).increments(t)
    assert_allclose(dth, dth0, rtol=0, atol=1e-16)
    assert_allclose(dv, dv0, rtol=0, atol=2e-15)


@pytest.mark.parametrize("rate_hz,k0", [(100.0, 1700), (1.0, 52)])
def test_vehicle_truth_at_sea_matches_quadrature(rate_hz, k0):
    """VehicleTruth of the servo schedule on a ship in a rough sea against quad of the
    reference gimbal composed with the vehicle's rates (1e-12 rad, 1e-10 m/s)."""
    cmd, e, s = _servo()
    ref = Reference(cmd, e)
    v = Vehicle(VehicleConfig.from_dict({"motion": "transit", "heading_deg": 40.0,
                                         "sea_state": "rough"}), SITE)
    t = sample_times_ns(rate_hz, k0, k0 + 3)
    dth, dv = VehicleTruth(s, v).increments(t)

    def integrand(x, c):
        _, _, w_iv_v, f_v, _, _ = v.kinematics(np.array([x]))
        return ref.integrand(x, w_iv_v[0], f_v[0])[c]

    for i in range(2):
        a, b = t[i] / NS, t[i + 1] / NS
        cuts = np.concatenate([cmd.breakpoints(int(t[i]), int(t[i + 1])),
                               v.breakpoints(int(t[i]), int(t[i + 1]))]) / NS
        edges = [a, *sorted(x for x in cuts if a < x < b), b]
        want = [sum(integrate.quad(integrand, lo, hi, args=(c,), epsabs=1e-16, epsrel=1e-13,
                                   limit=200)[0] for lo, hi in zip(edges[:-1], edges[1:]))
                for c in range(6)]
        assert_allclose(dth[i], want[:3], rtol=0, atol=1e-12)
        assert_allclose(dv[i], want[3:], rtol=0, atol=1e-10)


LEVER = np.array([0.1, -0.05, 0.12])


def test_vehicle_truth_with_a_lever_arm_and_the_servo_terms_is_the_moored_truth():
    """With a lever arm, VehicleTruth (its terms from the interpolated total rate) and Truth
    (closed forms, quadrature of rate^2 on rippling turns) agree on a calm mooring over
    the first 75 s (two turns): 1e-15 rad, and 1e-11 m/s for the Earth's centrifugal term
    on the offset that Truth neglects (|w_ie|^2 r = 8e-10 m/s^2 here, 8e-12 m/s a sample;
    the lever-arm terms of the rippling turns are 1e-5 m/s a sample)."""
    _, _, s = _servo()
    v = Vehicle(VehicleConfig.from_dict({"motion": "moored", "sea_state": "none"}), SITE)
    t = sample_times_ns(100.0, 0, 7_501)
    dth, dv = VehicleTruth(s, v, lever_arm_m=LEVER).increments(t)
    dth0, dv0 = Truth(s, SITE, lever_arm_m=LEVER).increments(t)
    assert_allclose(dth, dth0, rtol=0, atol=1e-15)
    assert_allclose(dv, dv0, rtol=0, atol=1e-11)


@pytest.mark.parametrize("rate_hz,k0", [(100.0, 2999), (100.0, 1700), (1.0, 44)])
def test_lever_arm_with_the_servo_terms_matches_quadrature(rate_hz, k0):
    """With a lever arm: quad of ``f_b + w x (w x r) + 2 w_ie_b x (w x r)`` (w the gimbal
    rate) plus the tangential term in closed form, ``(w(t1-) - w(t0-)) x r`` (with the
    rate steps at the rippling turn's ends), across a turn start, inside a turn and across
    a turn end at 1 Hz (1e-12 rad, 1e-10 m/s)."""
    cmd, e, s = _servo()
    ref = Reference(cmd, e)
    t = sample_times_ns(rate_hz, k0, k0 + 3)
    dth, dv = Truth(s, SITE, lever_arm_m=LEVER).increments(t)
    w_v, f_v = earth_rate_vehicle(SITE), specific_force_vehicle(SITE)

    def gimbal_rate(x):
        a, r = ref.angles_rates(x)
        return np.array([np.cos(a[1]) * r[0], -np.sin(a[1]) * r[0], r[1]])

    def sensor(x, c):
        w = gimbal_rate(x)
        c_bv = quat_to_dcm(ref.attitude(x)).T
        wr = np.cross(w, LEVER)
        return (c_bv @ f_v + np.cross(w, wr) + 2.0 * np.cross(c_bv @ w_v, wr))[c]

    for i in range(2):
        a, b = t[i] / NS, t[i + 1] / NS
        edges = [a, *(cmd.breakpoints(int(t[i]), int(t[i + 1])) / NS), b]
        want = np.array([sum(integrate.quad(sensor, lo, hi, args=(c,), epsabs=1e-16,
                                            epsrel=1e-13, limit=200)[0]
                             for lo, hi in zip(edges[:-1], edges[1:])) for c in range(3)])
        want += np.cross(gimbal_rate(b - 1e-10) - gimbal_rate(a - 1e-10), LEVER)
        assert_allclose(dth[i], _quad_ref(ref, t[i:i + 2], w_v, f_v)[:3], rtol=0, atol=1e-12)
        assert_allclose(dv[i], want, rtol=0, atol=1e-10)
