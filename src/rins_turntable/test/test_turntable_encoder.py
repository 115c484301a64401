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
from rins_turntable.encoder import EncoderModel, gimbal_kinematics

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
