"""Stream synchroniser: exact-stamp pairing, bounded waiting, every fault counted (ROS-free)."""
from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from rins_common.rotation import quat_conj, quat_mul, quat_to_rotvec
from rins_common.site import Site
from rins_common.timing import sample_times_ns
from rins_ins.config import InsConfig
from rins_ins.navigator import Navigator
from rins_ins.outputs import (
    STATUS_BACKWARDS,
    STATUS_CLOCK_JUMP,
    STATUS_DUPLICATE,
    STATUS_GIMBAL_MISSING,
    STATUS_IMU_GAP,
    STATUS_NONFINITE,
)
from rins_ins.sync import StreamSync, TruthBuffer, TruthState
from rins_kinematics.schedule import yuan16
from rins_kinematics.truth import Truth

RATE = 100.0
SCHED = yuan16()
SITE = Site()


def stream(k0: int, k1: int):
    """IMU interval means and gimbal states for samples k0+1 .. k1 (yuan16, truth)."""
    t = sample_times_ns(RATE, k0, k1 + 1)
    dth, dv = Truth(SCHED, SITE).increments(t)
    dt = np.diff(t)[:, None] * 1e-9
    g = SCHED.state(t[1:])
    return t[1:], dth / dt, dv / dt, g.rot_vehicle_imu, g.omega_vi_i


def feed(sync, t, w, f, q, om, gimbal_first=False, skip_gimbal=(), skip_imu=()):
    for i in range(len(t)):
        if gimbal_first and i not in skip_gimbal:
            sync.add_gimbal(t[i], q[i], om[i])
        if i not in skip_imu:
            sync.add_imu(t[i], w[i], f[i])
        if not gimbal_first and i not in skip_gimbal:
            sync.add_gimbal(t[i], q[i], om[i])


def cat(segments):
    """Released samples of several segments, concatenated."""
    return (np.concatenate([s.t_ns[1:] for s in segments]),
            np.concatenate([s.dtheta_b for s in segments]),
            np.concatenate([s.rot_vehicle_imu for s in segments]),
            np.concatenate([s.status for s in segments]))


def angle(q_a, q_b):
    return np.linalg.norm(quat_to_rotvec(quat_mul(quat_conj(q_a), q_b)), axis=-1)


@pytest.mark.parametrize("gimbal_first", [False, True])
def test_paired_streams_give_the_increments_back(gimbal_first):
    t, w, f, q, om = stream(2990, 3100)          # 29.9 s .. 31 s: into the first turn
    sync = StreamSync(InsConfig(), t0_ns=int(sample_times_ns(RATE, 2990, 2991)[0]))
    feed(sync, t, w, f, q, om, gimbal_first)
    segs = sync.take()
    assert len(segs) == 1 and not segs[0].reset
    s = segs[0]
    assert_array_equal(s.t_ns[1:], t)
    dt = np.diff(s.t_ns)[:, None] * 1e-9
    # mean * dt recovers the increment to rounding (1 ulp of the mean times dt)
    assert_allclose(s.dtheta_b, w * dt, rtol=1e-15, atol=0)
    assert_allclose(s.dv_b, f * dt, rtol=1e-15, atol=0)
    assert np.max(angle(s.rot_vehicle_imu, q)) < 1e-15
    assert_array_equal(s.status, 0)
    assert sync.counters.imu_samples == len(t) and sync.counters.gimbal_missing == 0
    assert sync.pending == 0 and sync.newest_released_ns == t[-1]


def test_imu_waits_for_its_partner_then_pairs():
    t, w, f, q, om = stream(0, 5)
    sync = StreamSync(InsConfig())
    for i in range(5):
        sync.add_imu(t[i], w[i], f[i])
    assert sync.pending == 5 and sync.take() == []
    for i in range(5):
        sync.add_gimbal(t[i], q[i], om[i])
    (s,) = sync.take()
    assert_array_equal(s.status, 0)


def test_missing_gimbal_sample_is_flagged_and_interpolated():
    t, w, f, q, om = stream(3000, 3100)          # inside the first turn (constant rate)
    sync = StreamSync(InsConfig(), t0_ns=int(sample_times_ns(RATE, 3000, 3001)[0]))
    feed(sync, t, w, f, q, om, skip_gimbal=(40, 41, 42))
    tt, _, qq, st = cat(sync.take())
    assert_array_equal(tt, t)
    missing = np.nonzero(st & STATUS_GIMBAL_MISSING)[0]
    assert_array_equal(missing, [40, 41, 42])
    assert sync.counters.gimbal_missing == 3
    # slerp between the neighbours is exact for a constant-rate turn about a fixed axis
    assert np.max(angle(qq, q)) < 1e-12


def test_dead_gimbal_stream_releases_after_the_timeout_with_prediction():
    cfg = InsConfig(sync_timeout_s=0.2)
    t, w, f, q, om = stream(3000, 3200)
    sync = StreamSync(cfg, t0_ns=int(sample_times_ns(RATE, 3000, 3001)[0]))
    for i in range(100):
        sync.add_imu(t[i], w[i], f[i])
        sync.add_gimbal(t[i], q[i], om[i])
    for i in range(100, 200):                    # the gimbal stops publishing
        sync.add_imu(t[i], w[i], f[i])
        # bounded waiting: never more than timeout / period samples held
        assert sync.pending <= 21
    tt, _, qq, st = cat(sync.take())
    assert len(tt) == 200 - sync.pending
    assert np.all(st[100:] & STATUS_GIMBAL_MISSING) and not np.any(st[:100])
    # predicted from the last gimbal state with its rate: exact in a constant-rate turn
    assert np.max(angle(qq, q[:len(tt)])) < 1e-12
    sync.advance(int(t[-1]) + 10**9)             # /clock leads the samples: no release
    assert sync.pending == 21
    sync.flush()                                 # end of stream: the rest is released
    assert sync.pending == 0
    assert sync.counters.gimbal_missing == 100


def test_buffer_bound_releases_the_oldest():
    cfg = InsConfig(sync_buffer_samples=16, sync_timeout_s=0.49)
    t, w, f, q, om = stream(0, 40)
    sync = StreamSync(cfg)
    for i in range(40):
        sync.add_imu(t[i], w[i], f[i])
        assert sync.pending <= 16
    assert sync.counters.gimbal_missing == 40 - 16


def test_gimbal_at_another_stamp_is_never_paired_silently():
    t, w, f, q, om = stream(0, 30)
    sync = StreamSync(InsConfig())
    for i in range(30):
        sync.add_imu(t[i], w[i], f[i])
        sync.add_gimbal(t[i] + 1, q[i], om[i])   # one nanosecond off
    _, _, _, st = cat(sync.take())
    assert np.all(st & STATUS_GIMBAL_MISSING)


def test_duplicate_and_backwards_imu_samples_are_dropped():
    t, w, f, q, om = stream(0, 20)
    sync = StreamSync(InsConfig())
    for i in range(20):
        sync.add_imu(t[i], w[i], f[i])
        if i == 10:
            sync.add_imu(t[i], w[i] * 2, f[i])         # duplicate stamp
            sync.add_imu(t[i - 3], w[i - 3], f[i - 3])  # 30 ms back: a stray sample
        sync.add_gimbal(t[i], q[i], om[i])
    assert sync.counters.duplicates == 1 and sync.counters.backwards == 1
    assert sync.take_events() == 0      # tied to the stream position, not to the batch
    tt, dth, _, st = cat(sync.take())
    assert_array_equal(tt, t)
    assert_allclose(dth, w * 0.01, rtol=1e-15)
    # both flags ride on the next accepted sample (11), in the output covering the fault
    expected = np.zeros(20, dtype=int)
    expected[11] = STATUS_DUPLICATE | STATUS_BACKWARDS
    assert_array_equal(st, expected)


def test_nonfinite_imu_sample_is_dropped_and_bridged():
    t, w, f, q, om = stream(0, 20)
    w = w.copy()
    w[7, 1] = np.nan
    sync = StreamSync(InsConfig())
    feed(sync, t, w, f, q, om)
    (s,) = sync.take()
    assert_array_equal(s.t_ns[1:], np.delete(t, 7))
    i = 7                                         # the next sample covers both intervals
    assert s.t_ns[i + 1] - s.t_ns[i] == 2 * 10**7
    assert_allclose(s.dtheta_b[i], w[8] * 0.02, rtol=1e-15)
    assert s.status[i] == STATUS_NONFINITE
    assert sync.counters.nonfinite == 1 and sync.counters.gaps == 0


def test_gap_is_flagged_and_bridged_by_the_stamps():
    t, w, f, q, om = stream(0, 30)
    sync = StreamSync(InsConfig())
    feed(sync, t, w, f, q, om, skip_imu=(10, 11, 12))
    (s,) = sync.take()
    i = 10
    assert s.t_ns[i + 1] - s.t_ns[i] == 4 * 10**7
    assert_allclose(s.dtheta_b[i], w[13] * 0.04, rtol=1e-15)
    assert s.status[i] == STATUS_IMU_GAP and sync.counters.gaps == 1
    assert np.count_nonzero(s.status) == 1


def test_nonfinite_gimbal_sample_leaves_its_imu_sample_unpaired():
    t, w, f, q, om = stream(3000, 3050)
    q = q.copy()
    q[20, 0] = np.inf
    sync = StreamSync(InsConfig(), t0_ns=int(sample_times_ns(RATE, 3000, 3001)[0]))
    feed(sync, t, w, f, q, om)
    _, _, qq, st = cat(sync.take())
    assert st[20] == STATUS_GIMBAL_MISSING
    assert sync.counters.nonfinite == 1 and sync.counters.gimbal_missing == 1
    assert np.max(angle(np.delete(qq, 20, 0), np.delete(q, 20, 0))) < 1e-15


@pytest.mark.parametrize("gimbal_first", [False, True])
def test_clock_jump_back_restarts_navigation(gimbal_first):
    t, w, f, q, om = stream(2900, 3300)          # 29 s .. 33 s
    sync = StreamSync(InsConfig(clock_jump_s=1.0), t0_ns=int(sample_times_ns(RATE, 2900, 2901)[0]))
    feed(sync, t, w, f, q, om, gimbal_first)
    first = sync.take()
    # both streams restart at 30.5 s, inside a turn (e.g. a replay started again)
    j = 150
    feed(sync, t[j:], w[j:], f[j:], q[j:], om[j:], gimbal_first)
    segs = sync.take()
    assert sync.counters.clock_jumps == 1 and sync.counters.gimbal_missing == 0
    reset = [s for s in segs if s.reset]
    assert len(reset) == 1 and segs[-1] is reset[0]
    r = reset[0]
    assert r.t_ns[0] == t[j] and len(r) == len(t) - j - 1
    assert_array_equal(r.t_ns[1:], t[j + 1:])
    # the restart takes the gimbal of its own stamp, in a turn: no old-epoch state
    assert angle(r.rot_vehicle_imu0, q[j]) < 1e-15
    assert np.max(angle(r.rot_vehicle_imu, q[j + 1:])) < 1e-15
    assert r.status[0] == STATUS_CLOCK_JUMP and not np.any(r.status[1:])
    assert sum(len(s) for s in first) == len(t)
    assert sync.counters.imu_samples == 2 * len(t) - j


def test_release_does_not_depend_on_when_segments_are_taken():
    t, w, f, q, om = stream(0, 200)
    a, b = StreamSync(InsConfig()), StreamSync(InsConfig())
    parts = []
    for i in range(200):
        for s in (a, b):
            s.add_imu(t[i], w[i], f[i])
            if i % 17:
                s.add_gimbal(t[i], q[i], om[i])
        if i % 7 == 0:
            parts += b.take()
    parts += b.take()
    ta, da, qa, sa = cat(a.take())
    tb, db, qb, sb = cat(parts)
    assert_array_equal(ta, tb)
    assert_array_equal(da, db)
    assert_array_equal(qa, qb)
    assert_array_equal(sa, sb)


def test_segments_navigate_like_the_batch_path():
    # sync (the node's path) -> Navigator equals the Navigator fed directly (the
    # batch path), to the rounding of mean * dt (brief: graph = batch to 1e-9)
    k1 = 3 * 720 * 100 // 10   # 216 s: the first steps of the sequence
    t, w, f, q, om = stream(0, k1)
    cfg = InsConfig(output_rate_hz=10.0)
    sync = StreamSync(cfg)
    feed(sync, t, w, f, q, om)
    nav = Navigator(SITE, cfg)
    sol = [nav.update(s.t_ns, s.dtheta_b, s.dv_b, s.rot_vehicle_imu) for s in sync.take()]
    ref = Navigator(SITE, cfg)
    tt = np.r_[0, t]
    dth, dv = Truth(SCHED, SITE).increments(tt)
    r = ref.update(tt, dth, dv, SCHED.rot_vehicle_imu)
    lat = np.concatenate([s.lat_rad for s in sol])
    assert_allclose(lat, r.lat_rad, rtol=1e-15)
    q_a = np.concatenate([s.rot_n_vehicle for s in sol])
    assert np.max(angle(q_a, r.rot_n_vehicle)) < 1e-12


def test_truth_exact_interpolated_waiting_and_missing():
    tb = TruthBuffer(InsConfig(sync_timeout_s=0.2))
    q = np.array([0.0, 0.0, 0.0, 1.0])
    tb.add_fix(10**9, 0.6, 2.2, 5.0)
    tb.add_odom(10**9, q, [0.0, 0.0, 0.0])
    r = tb.find(10**9).sample
    assert (r.lat_rad, r.lon_rad, r.height_m) == (0.6, 2.2, 5.0)
    assert tb.find(1_500_000_000).state is TruthState.WAIT          # may still come
    tb.add_fix(2 * 10**9, 0.8, 2.2, 5.0)
    tb.add_odom(2 * 10**9, q, [1.0, 0.0, 0.0])
    r = tb.find(1_500_000_000).sample                               # another truth rate: bracketed
    assert_allclose([r.lat_rad, r.vel_n[0]], [0.7, 0.5])
    assert tb.find(2_100_000_000).state is TruthState.WAIT
    tb.advance(2_310_000_000)                          # newer stamps seen: it is missing
    assert tb.find(2_100_000_000).state is TruthState.MISSING
    tb.add_fix(3 * 10**9, np.nan, 2.2, 5.0)            # non-finite truth is ignored
    tb.prune(2_100_000_000)
    assert tb.find(10**9).state is not TruthState.FOUND


def test_truth_find_is_typed_found_wait_or_missing():
    tb = TruthBuffer(InsConfig(sync_timeout_s=0.2))
    q = np.array([0.0, 0.0, 0.0, 1.0])
    for t, lat in ((10**9, 0.6), (2 * 10**9, 0.8)):
        tb.add_fix(t, lat, 2.2, 5.0)
        tb.add_odom(t, q, [0.0, 0.0, 0.0])
    r = tb.find(1_500_000_000)
    assert r.state is TruthState.FOUND and r.sample.lat_rad == pytest.approx(0.7)
    w = tb.find(2_100_000_000)
    assert w.state is TruthState.WAIT and w.sample is None
    tb.advance(2_310_000_000)
    m = tb.find(2_100_000_000)
    assert m.state is TruthState.MISSING and m.sample is None
    assert tb.find(10**9).sample.lat_rad == 0.6
