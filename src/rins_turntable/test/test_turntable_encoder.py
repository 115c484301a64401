"""Encoder model: exact by default, quantization and latency as documented."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from rins_common.errors import UserError
from rins_common.rotation import quat_conj, quat_mul, quat_to_rotvec
from rins_common.units import ARCSEC, DEG, NS
from rins_kinematics.schedule import yuan16
from rins_turntable.encoder import (
    EncoderModel,
    JointErrors,
    attitude_error_vehicle,
    gimbal_kinematics,
)

FIELDS = [f.name for f in dataclasses.fields(yuan16().state(0))]


@pytest.fixture(scope="module")
def sched():
    return yuan16(accel_deg_s2=6.0)  # rates vary continuously: latency shows in rates too


@pytest.fixture(scope="module")
def times(sched):
    return np.arange(0, 2 * sched.cycle_ns, 7_777_777, dtype=np.int64)


def test_default_reports_the_true_state_exactly(sched, times):
    enc = EncoderModel()
    assert enc.exact
    got, true = enc.read(sched, times), sched.state(times)
    for f in FIELDS:
        assert_array_equal(getattr(got, f), getattr(true, f), err_msg=f)
    x = np.array([0.1, -3.0, 12.5])
    assert_array_equal(enc.quantize(x), x)


def test_quantization(sched, times):
    step_arcsec = 1296000 / 2**20   # a 20-bit encoder: 1.236 arcsec
    enc = EncoderModel(resolution_arcsec=step_arcsec)
    got, true = enc.read(sched, times), sched.state(times)
    step = step_arcsec * ARCSEC
    err = got.angles_rad - true.angles_rad
    assert np.max(np.abs(err)) <= 0.5 * step * (1 + 1e-9)
    counts = got.angles_rad / step
    assert_allclose(counts, np.round(counts), atol=1e-6)   # whole counts (float of ~1e7)
    # turning, the error sweeps the whole step: its spread is close to uniform, std step/sqrt(12)
    turning = true.phase == 1
    assert_allclose(np.std(err[turning, 0][err[turning, 0] != 0]) / step, 12 ** -0.5, rtol=0.1)
    assert_array_equal(enc.quantize(got.angles_rad), got.angles_rad)  # idempotent
    # attitude and rate follow the reported angles; rates are not quantized
    q, omega = gimbal_kinematics(got.angles_rad, got.rates_rad_s)
    assert_array_equal(got.rot_vehicle_imu, q)
    assert_array_equal(got.rates_rad_s, true.rates_rad_s)
    assert_allclose(got.omega_vi_i, true.omega_vi_i, atol=1e-15 + 12 * DEG * step)
    # the attitude error is at most the two half steps
    dphi = np.linalg.norm(quat_to_rotvec(quat_mul(quat_conj(true.rot_vehicle_imu),
                                                   got.rot_vehicle_imu)), axis=1)
    assert np.max(dphi) <= np.sqrt(2) * 0.5 * step * (1 + 1e-6)
    # bookkeeping stays the controller's own
    for f in ("t_ns", "cycle", "step", "phase", "time_in_step_s"):
        assert_array_equal(getattr(got, f), getattr(true, f), err_msg=f)


def test_latency(sched, times):
    lat_s = 0.0125
    enc = EncoderModel(latency_s=lat_s)
    assert enc.latency_ns == 12_500_000
    got = enc.read(sched, times)
    late = times >= enc.latency_ns
    seen = sched.state(times[late] - enc.latency_ns)
    for f in ("angles_rad", "rates_rad_s", "rot_vehicle_imu", "omega_vi_i"):
        assert_array_equal(getattr(got, f)[late], getattr(seen, f), err_msg=f)
    early = ~late
    assert early.any()
    assert_array_equal(got.angles_rad[early], 0.0)
    assert_array_equal(got.rates_rad_s[early], 0.0)
    # lag during a turn: reported angle = true angle - rate * latency (+ accel term)
    t = np.array([40 * NS])  # cruise phase of turn 1 at 12 deg/s
    lag = sched.state(t).angles_rad - enc.read(sched, t).angles_rad
    assert_allclose(lag[0], [0.0, 12 * DEG * lat_s], atol=1e-13)


def test_gimbal_kinematics_matches_schedule(sched, times):
    true = sched.state(times)
    q, omega = gimbal_kinematics(true.angles_rad, true.rates_rad_s)
    dphi = np.linalg.norm(quat_to_rotvec(quat_mul(quat_conj(true.rot_vehicle_imu), q)), axis=1)
    assert np.max(dphi) < 5e-15
    assert_allclose(omega, true.omega_vi_i, atol=1e-15)


@pytest.mark.parametrize("kw,key", [
    ({"resolution_arcsec": -1.0}, "turntable.encoder.resolution_arcsec"),
    ({"latency_s": float("nan")}, "turntable.encoder.latency_s"),
    ({"latency_s": float("inf")}, "turntable.encoder.latency_s"),
])
def test_bad_parameters(kw, key):
    with pytest.raises(UserError, match=key.replace(".", r"\.")):
        EncoderModel(**kw)


# --- angle errors of the encoders (issue 14) --------------------------------------------

ERRS = dict(outer=JointErrors(scale_ppm=40.0, harmonic1_arcsec=6.0, harmonic1_phase_deg=30.0,
                              harmonic2_arcsec=2.0, harmonic2_phase_deg=-70.0),
            inner=JointErrors(scale_ppm=-25.0, harmonic1_arcsec=3.0, harmonic2_arcsec=5.0,
                              harmonic2_phase_deg=15.0))


def test_angle_errors_and_rates_are_consistent(sched, times):
    enc = EncoderModel(**ERRS)
    assert not enc.exact
    got, true = enc.read(sched, times), sched.state(times)
    err = got.angles_rad - true.angles_rad
    # bounded by |s| * |a| + A1 + A2 of each joint
    for col, j in ((0, ERRS["outer"]), (1, ERRS["inner"])):
        bound = (abs(j.scale_ppm) * 1e-6 * np.abs(true.angles_rad[:, col])
                 + (j.harmonic1_arcsec + j.harmonic2_arcsec) * ARCSEC)
        assert np.all(np.abs(err[:, col]) <= bound * (1 + 1e-12) + 1e-18)
    # the reported rate is the time derivative of the reported angle: central differences
    # 100 us apart inside constant-rate turns (both ends in the same turn). Truncation:
    # rate^3 h^2 (A1 + 4 A2) / 6 < 1e-15; rounding: 1e-15 * |a| / h < 1e-10 rad/s.
    flat = yuan16()
    h = 100_000
    t = times[times > h]
    lo, hi = flat.state(t - h), flat.state(t + h)
    t = t[(lo.phase == 1) & (hi.phase == 1) & (lo.step == hi.step)]
    assert len(t) > 1000
    d = (enc.read(flat, t + h).angles_rad - enc.read(flat, t - h).angles_rad) / (2 * h / NS)
    assert_allclose(enc.read(flat, t).rates_rad_s, d, rtol=0, atol=1e-9)
    # attitude and omega follow the reported angles and rates
    q, omega = gimbal_kinematics(got.angles_rad, got.rates_rad_s)
    assert_array_equal(got.rot_vehicle_imu, q)
    assert_array_equal(got.omega_vi_i, omega)


def test_white_noise_is_a_function_of_the_stamp(sched):
    sigma = 2.0
    enc = EncoderModel(outer=JointErrors(noise_arcsec=sigma), inner=JointErrors(noise_arcsec=sigma),
                       seed=11)
    t = np.arange(0, 200_000, dtype=np.int64) * 10_000_000
    noise = (enc.read(sched, t).angles_rad - sched.state(t).angles_rad) / ARCSEC
    # 2e5 draws: the sample std has a relative sampling error of 1/sqrt(2N) = 0.16 %
    assert_allclose(np.std(noise, axis=0), sigma, rtol=0.01)
    assert_allclose(np.mean(noise, axis=0), 0.0, atol=5 * sigma / np.sqrt(len(t)))
    assert abs(np.corrcoef(noise[:, 0], noise[:, 1])[0, 1]) < 0.01   # joints independent
    assert abs(np.corrcoef(noise[1:, 0], noise[:-1, 0])[0, 1]) < 0.01  # white
    # chunking does not matter; another seed gives another draw
    part = enc.read(sched, t[1000:1003]).angles_rad
    assert_array_equal(part, enc.read(sched, t[:2000]).angles_rad[1000:1003])
    other = EncoderModel(outer=JointErrors(noise_arcsec=sigma), seed=12).read(sched, t[:100])
    assert not np.allclose(other.angles_rad[:, 0], enc.read(sched, t[:100]).angles_rad[:, 0])


def test_attitude_error_vehicle_is_the_first_order_rotation(sched, times):
    enc = EncoderModel(**ERRS)
    got, true = enc.read(sched, times), sched.state(times)
    exact = quat_to_rotvec(quat_mul(got.rot_vehicle_imu, quat_conj(true.rot_vehicle_imu)))
    lin = attitude_error_vehicle(true.angles_rad, got.angles_rad - true.angles_rad)
    # the neglected terms are of second order: at most |da|^2 (|da| up to 1.3e-4 rad)
    da = np.max(np.abs(got.angles_rad - true.angles_rad))
    assert_allclose(lin, exact, rtol=0, atol=da**2)
    assert np.max(np.abs(lin)) > 1e-5   # the test is not vacuous


@pytest.mark.parametrize("kw,key", [
    ({"outer": JointErrors(noise_arcsec=-1.0)}, "turntable.encoder.outer.noise_arcsec"),
    ({"inner": JointErrors(scale_ppm=float("nan"))}, "turntable.encoder.inner.scale_ppm"),
    ({"seed": -3}, "turntable.encoder.seed"),
])
def test_bad_joint_errors(kw, key):
    with pytest.raises(UserError, match=key.replace(".", r"\.")):
        EncoderModel(**kw)
