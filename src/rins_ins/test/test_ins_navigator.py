"""Un-rotation and the Navigator (block and vehicle frames), ROS-free."""
from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from rins_common import earth
from rins_common.rotation import (
    IDENTITY,
    quat_conj,
    quat_from_rotvec,
    quat_mul,
    quat_rotate,
    quat_to_rotvec,
    slerp,
)
from rins_common.site import Site
from rins_common.timing import sample_times_ns
from rins_ins.config import InsConfig
from rins_ins.navigator import (
    Navigator,
    gimbal_interval,
    unrotate_increments,
    vehicle_attitude,
)
from rins_ins.strapdown import Strapdown, initial_state
from rins_kinematics.schedule import yuan16
from rins_kinematics.truth import Truth, earth_rate_vehicle, specific_force_vehicle

SITE = Site(36.0, 127.0, 0.0)
SCHED = yuan16()
RATE = 100.0


def angle(q_a, q_b):
    return np.linalg.norm(quat_to_rotvec(quat_mul(quat_conj(q_a), q_b)), axis=-1)


def test_unrotated_increments_are_the_vehicle_truth_over_a_cycle():
    # (U2) is exact for constant-rate turns: the un-rotated increments of the error-free
    # IMU are Earth rate and -gravity in the vehicle frame, during stops and turns,
    # to rounding (relative 1e-12 of the increment: products of unit quaternions)
    t = sample_times_ns(RATE, 0, 72_001)                    # one 720 s cycle
    dth, dv = Truth(SCHED, SITE).increments(t)
    q = SCHED.rot_vehicle_imu(t)
    dth_v, dv_v = unrotate_increments(dth, dv, q[:-1], q[1:])
    dt = np.diff(t)[:, None] * 1e-9
    assert_allclose(dth_v / dt, np.broadcast_to(earth_rate_vehicle(SITE), dth_v.shape),
                    rtol=0, atol=1e-12 * earth.OMEGA_IE + 1e-12 * 12 * np.pi / 180)
    assert_allclose(dv_v / dt, np.broadcast_to(specific_force_vehicle(SITE), dv_v.shape),
                    rtol=0, atol=1e-12 * 9.8)


def test_first_order_unrotation_error_is_what_the_sinc_factor_removes():
    # without the sinc correction the mean of gravity turning at 12 deg/s about E is
    # short by (W h)^2 / 24 = 1.8e-7 relative: check the correction is that size
    t = sample_times_ns(RATE, 7500, 7601)                   # step 2: turn about +E, 75 s
    dth, dv = Truth(SCHED, SITE).increments(t)
    q = SCHED.rot_vehicle_imu(t)
    _, dv_v = unrotate_increments(dth, dv, q[:-1], q[1:])
    _, q_mid = gimbal_interval(q[:-1], q[1:])
    naive = quat_rotate(q_mid, dv)
    turn_rad = 12.0 * np.pi / 180.0 * 0.01
    assert_allclose((dv_v - naive)[:, 2] / dv_v[:, 2], turn_rad ** 2 / 24.0, rtol=1e-3)


def test_compiled_unrotation_equals_the_vectorised_formula():
    # (U2) written with the array rotation functions, independently of the compiled
    # per-interval kernel: random gimbal intervals up to 60 deg (beyond any real step)
    rng = np.random.default_rng(7)
    n = 500
    qa = quat_from_rotvec(rng.normal(size=(n, 3)))
    qa = qa * np.where(qa[:, 3:] < 0, -1.0, 1.0)
    r = rng.normal(size=(n, 3))
    r *= rng.uniform(0.0, np.pi / 3, size=(n, 1)) / np.linalg.norm(r, axis=1, keepdims=True)
    r[:50] = 0.0                                           # stops: no gimbal motion at all
    qb = quat_mul(qa, quat_from_rotvec(r))
    dth, dv = rng.normal(size=(n, 3)) * 1e-3, rng.normal(size=(n, 3)) * 0.1
    frac = rng.uniform(0.0, 1.0, size=n)
    frac[::7] = 1.0
    q_mid = quat_mul(qa, quat_from_rotvec(0.5 * r))
    ang = np.linalg.norm(r, axis=1)
    axis = quat_rotate(q_mid, r / np.where(ang > 0, ang, 1.0)[:, None])
    sinc = np.sinc(ang / (2 * np.pi))[:, None]

    def mean_corrected(v):
        par = axis * np.sum(axis * v, axis=1, keepdims=True)
        return par + (v - par) / sinc

    want_dth = mean_corrected(quat_rotate(q_mid, dth - r))
    want_dv = mean_corrected(quat_rotate(q_mid, dv))
    got_dth, got_dv, got_q = unrotate_increments(dth, dv, qa, qb, frac)
    # rounding of a handful of unit-quaternion products: a few 1e-16 of |dtheta - r| <= 1.1
    assert_allclose(got_dth, want_dth, rtol=0, atol=2e-15)
    assert_allclose(got_dv, want_dv, rtol=0, atol=1e-15)
    want_q = np.where((frac == 1.0)[:, None], qb, slerp(qa, qb, frac))
    assert_allclose(got_q, want_q, rtol=0, atol=1e-15)
    assert_allclose(unrotate_increments(dth, dv, qa, qb)[0], got_dth, rtol=0, atol=0)


def test_vehicle_attitude_un_rotates_the_block():
    q_n_imu = SCHED.rot_vehicle_imu(np.array([31 * 10**9, 100 * 10**9]))
    assert np.max(angle(vehicle_attitude(q_n_imu, q_n_imu), IDENTITY)) < 1e-15


@pytest.mark.parametrize("frame", ["block", "vehicle"])
def test_navigator_ideal_vehicle_solution(frame):
    cfg = InsConfig(nav_frame=frame, output_rate_hz=1.0)
    nav = Navigator(SITE, cfg)
    truth = Truth(SCHED, SITE)
    sols = []
    for k0 in range(0, 360_000, 90_000):                   # 1 h
        t = sample_times_ns(RATE, k0, k0 + 90_001)
        dth, dv = truth.increments(t)
        sols.append(nav.update(t, dth, dv, SCHED.rot_vehicle_imu))
    q_v = np.concatenate([s.rot_n_vehicle for s in sols])
    lat = np.concatenate([s.lat_rad for s in sols])
    # vehicle attitude: the site's (identity); the block frame's floor is a few nrad
    # (exact un-rotation leaves the vehicle frame only rounding)
    assert np.max(angle(q_v, SITE.rot_n_vehicle)) < (1e-8 if frame == "block" else 1e-12)
    assert np.max(np.abs(lat - SITE.lat_rad)) * 6.4e6 < 1e-3
    w = np.concatenate([s.omega_iv_v for s in sols])
    f = np.concatenate([s.f_v for s in sols])
    # rounding of the gimbal quaternions (1e-16 rad per sample, over dt = 0.01 s)
    assert_allclose(w, np.broadcast_to(earth_rate_vehicle(SITE), w.shape), atol=1e-13)
    assert_allclose(f, np.broadcast_to(specific_force_vehicle(SITE), f.shape), atol=1e-11)
    q_i = np.concatenate([s.rot_n_imu for s in sols])
    t_out = np.concatenate([s.t_ns for s in sols])
    assert np.max(angle(q_i, SCHED.rot_vehicle_imu(t_out))) < 1e-8


@pytest.mark.parametrize("frame", ["block", "vehicle"])
@pytest.mark.parametrize("source", ["array", "callable"])
def test_navigator_chunking_invariance(frame, source):
    cfg = InsConfig(nav_frame=frame, output_rate_hz=3.0)     # stamps inside intervals
    truth = Truth(SCHED, SITE)
    n = 8000                                                  # 80 s: stops and turns
    t = sample_times_ns(RATE, 0, n + 1)
    dth, dv = truth.increments(t)
    dth += 1e-9 * np.cos(np.arange(n))[:, None]
    q = SCHED.rot_vehicle_imu(t[1:])

    def gimbal(a, b):
        return q[a:b] if source == "array" else SCHED.rot_vehicle_imu

    whole = Navigator(SITE, cfg).update(t, dth, dv, gimbal(0, n))
    nav = Navigator(SITE, cfg)
    cuts = [0, 1, 2, 777, 3000, 3001, 5555, n]
    parts = [nav.update(t[a:b + 1], dth[a:b], dv[a:b], gimbal(a, b))
             for a, b in zip(cuts[:-1], cuts[1:])]
    for f in ("t_ns", "lat_rad", "lon_rad", "vel_n", "rot_n_vehicle", "rot_n_imu",
              "omega_iv_v", "f_v"):
        assert_allclose(np.concatenate([getattr(p, f) for p in parts]), getattr(whole, f),
                        rtol=1e-12, atol=1e-15)


def test_output_gimbal_between_samples_is_slerped_exactly():
    cfg = InsConfig(output_rate_hz=3.0)
    t = sample_times_ns(RATE, 3000, 3301)                    # in the first turn
    dth, dv = Truth(SCHED, SITE).increments(t)
    nav = Navigator(SITE, cfg, t0_ns=int(t[0]), rot_vehicle_imu0=SCHED.rot_vehicle_imu(t[:1])[0])
    sol = nav.update(t, dth, dv, SCHED.rot_vehicle_imu(t[1:]))
    assert len(sol) == 9 and np.any(sol.t_ns % 10**7 != 0)
    assert np.max(angle(sol.rot_vehicle_imu, SCHED.rot_vehicle_imu(sol.t_ns))) < 1e-12


def test_slerp_halfway():
    q = slerp(IDENTITY, np.array([0.0, 0.0, 1.0, 0.0]), np.array(0.5))
    assert_allclose(q, [0.0, 0.0, np.sqrt(0.5), np.sqrt(0.5)], atol=1e-15)


def test_late_encoder_angles_touch_only_the_attitude():
    # encoder one sample (10 ms) late. Block mode: the attitude output is wrong by the
    # turn during the latency (12 deg/s * 10 ms = 0.12 deg during turns); the position
    # only through the turn-boundary terms (S4a), applied one sample late: within the
    # algorithmic floor, less than the plain two-sample terms' (no encoder at all) and
    # measured 1.7e-7 m of 6.1e-6 m. Vehicle mode: the late angles define a frame rigidly
    # tied to the block (block * late^-1), and (U2) gives that frame's exact
    # increments (the late turn boundaries still fall on sample stamps), so the
    # solution is exact for that frame: the same attitude error, no position error.
    late_ns = 10**7

    def late(ts):
        return SCHED.rot_vehicle_imu(np.maximum(np.asarray(ts) - late_ns, 0))

    truth = Truth(SCHED, SITE)
    t = sample_times_ns(RATE, 0, 72_001)
    dth, dv = truth.increments(t)
    out = {}
    for frame in ("block", "vehicle"):
        for src in ("exact", "late"):
            nav = Navigator(SITE, InsConfig(nav_frame=frame, output_rate_hz=1.0))
            g = SCHED.rot_vehicle_imu if src == "exact" else late
            s = nav.update(t, dth, dv, g)
            n, e, _ = earth.position_error_m(s.lat_rad, s.lon_rad, s.height_m, SITE.lat_rad,
                                             SITE.lon_rad, SITE.height_m)
            out[frame, src] = (np.max(np.hypot(n, e)),
                               np.max(angle(s.rot_n_vehicle, SITE.rot_n_vehicle)))
    turn_in_latency = 12 * np.pi / 180 * 0.01
    plain = Strapdown(initial_state(SITE, InsConfig()), InsConfig()).update(t, dth, dv)
    n, e, _ = earth.position_error_m(plain.lat_rad, plain.lon_rad, plain.height_m,
                                     SITE.lat_rad, SITE.lon_rad, SITE.height_m)
    floor_plain = np.max(np.hypot(n, e))
    assert abs(out["block", "late"][0] - out["block", "exact"][0]) < 0.1 * floor_plain
    assert out["block", "exact"][0] < floor_plain
    assert_allclose(out["block", "late"][1], turn_in_latency, rtol=1e-3)
    assert_allclose(out["vehicle", "late"][1], turn_in_latency, rtol=1e-3)
    assert out["vehicle", "late"][0] < 1e-5
