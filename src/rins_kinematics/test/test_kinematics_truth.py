"""Exact truth increments of the moored, rotating IMU block.

The reference is an independent computation of the same motion: the full
attitude quaternion from ``Schedule.eval_pieces`` at quadrature nodes, the Earth
rate and gravity rotated into the block with ``quat_rotate`` (no decomposition
into cos/sin integrals), integrated with dense composite Gauss-Legendre (and
with ``scipy.integrate.quad`` on the turn-boundary samples).
"""
import numpy as np
import pytest
from scipy import integrate

from rins_common import earth
from rins_common.rotation import quat_conj, quat_rotate, quat_to_dcm
from rins_common.site import Site
from rins_common.timing import sample_times_ns
from rins_common.units import DEG, NS
from rins_kinematics.schedule import PHASE_TURN, none, yuan16
from rins_kinematics.truth import Truth, rot_n_imu, truth_increments, truth_state

SITE = Site(36.0, 127.0, 0.0)
# The tolerances of the issue: delta-theta 1e-13 rad, delta-v 1e-11 m/s per sample.
TOL_DTH = 1e-13
TOL_DV = 1e-11


def _rates(schedule, site, idx, tau):
    """omega_ib_b and f_b at local times tau of pieces idx (the independent integrand)."""
    _, rate, q = schedule.eval_pieces(idx, tau)
    q_n_imu = q  # rot_n_vehicle is the identity at the built-in sites (checked below)
    w_b = quat_rotate(quat_conj(q_n_imu), earth.earth_rate_n(site.lat_rad))
    w_b = w_b + schedule.pieces.axis_i[idx] * rate[..., None]
    f_b = quat_rotate(quat_conj(q_n_imu), -earth.gravity_n(site.lat_rad, site.height_m))
    return w_b, f_b


def _reference(schedule, site, t_ns, nodes=16):
    """Dense composite Gauss-Legendre of the full rotation, split at breakpoints.

    Panels of at most 0.2 rad of turn: 16-point Gauss-Legendre of cos/sin over 0.2 rad
    is exact to far below 1e-16 relative (remainder ~ 0.2^32 / 32!).
    """
    assert np.allclose(site.rot_n_vehicle, [0, 0, 0, 1])
    max_rate = float(np.max(np.abs(schedule.pieces.rate0) + np.abs(schedule.pieces.accel)
                            * (schedule.pieces.end_ns - schedule.pieces.start_ns) / NS))
    panels = max(1, int(np.ceil(max_rate * np.max(np.diff(t_ns)) / NS / 0.2)))
    x, w = np.polynomial.legendre.leggauss(nodes)
    u = ((np.arange(panels)[:, None] + 0.5 * (x[None, :] + 1.0)) / panels).ravel()
    wt = np.tile(w, panels) / (2.0 * panels)
    edges = sorted(set(t_ns.tolist()) | set(schedule.breakpoints(int(t_ns[0]),
                                                                  int(t_ns[-1])).tolist()))
    edges = np.array(edges, dtype=np.int64)
    _, idx, tau = schedule.locate(edges[:-1])
    T = np.diff(edges) / NS
    taus = tau[:, None] + T[:, None] * u[None, :]
    w_b, f_b = _rates(schedule, site, np.repeat(idx[:, None], len(u), axis=1), taus)
    dth = T[:, None] * np.einsum("mnj,n->mj", w_b, wt)
    dv = T[:, None] * np.einsum("mnj,n->mj", f_b, wt)
    owner = np.searchsorted(t_ns, edges[:-1], side="right") - 1
    out_th = np.zeros((len(t_ns) - 1, 3))
    out_v = np.zeros((len(t_ns) - 1, 3))
    np.add.at(out_th, owner, dth)
    np.add.at(out_v, owner, dv)
    return out_th, out_v


def test_stops_equal_analytic_earth_rate_and_gravity():
    sched = yuan16()
    t = sample_times_ns(100.0, 0, 72_001)
    dth, dv = truth_increments(sched, SITE, t)
    st = sched.state(t[:-1])
    stop = (st.phase != PHASE_TURN) & (sched.state(t[1:]).phase != PHASE_TURN)
    c_n_b = quat_to_dcm(rot_n_imu(sched, SITE, t[:-1]))[stop]
    dt = np.diff(t)[stop] / NS
    w_b = np.einsum("mji,j->mi", c_n_b, earth.earth_rate_n(SITE.lat_rad))  # C_b^n^T w_n
    f_b = np.einsum("mji,j->mi", c_n_b, [0.0, 0.0, earth.normal_gravity(SITE.lat_rad)])
    np.testing.assert_allclose(dth[stop], w_b * dt[:, None], rtol=0, atol=1e-20)
    np.testing.assert_allclose(dv[stop], f_b * dt[:, None], rtol=0, atol=1e-16)
    # magnitude check against the constants themselves (7.292115e-5 rad/s, WGS-84 g)
    np.testing.assert_allclose(np.linalg.norm(dth[stop], axis=1) / dt, earth.OMEGA_IE,
                               rtol=1e-14)


def test_full_cycle_at_100hz_matches_dense_quadrature_on_every_sample():
    sched = yuan16()
    t = sample_times_ns(100.0, 0, 72_001)
    dth, dv = Truth(sched, SITE).increments(t)
    ref_th, ref_v = _reference(sched, SITE, t)
    assert np.max(np.abs(dth - ref_th)) < TOL_DTH
    assert np.max(np.abs(dv - ref_v)) < TOL_DV


@pytest.mark.parametrize("rate_hz, offset_ns", [(7.0, 0), (33.3, 0), (100.0, 3_333_333),
                                                (1.0, 123_456_789)])
def test_intervals_straddling_turn_boundaries(rate_hz, offset_ns):
    """Stamps that do not fall on turn starts/ends: the split at breakpoints is exact."""
    sched = yuan16()
    n = int(sched.cycle_s * rate_hz)
    t = sample_times_ns(rate_hz, 0, n + 1) + offset_ns
    dth, dv = Truth(sched, SITE).increments(t)
    ref_th, ref_v = _reference(sched, SITE, t)
    assert np.max(np.abs(dth - ref_th)) < TOL_DTH
    assert np.max(np.abs(dv - ref_v)) < TOL_DV


@pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")
def test_turn_boundary_samples_match_scipy_quad():
    """Every sample containing a turn start or end, and a few inside turns, per component."""
    sched = yuan16()
    site = Site(-45.0, 10.0, 2500.0)
    rate = 100.0
    t = sample_times_ns(rate, 0, 72_001)
    dth, dv = Truth(sched, site).increments(t)
    bps = sched.breakpoints(0, int(t[-1]) + 1)
    ks = set()
    for b in bps:
        k = int(np.searchsorted(t, b, side="right")) - 1
        ks.update({k - 1, k})          # the samples ending and starting at the boundary
    ks.update({3000 + 7, 3000 + 750, 4499, 31_000 + 3})
    ks = sorted(k for k in ks if 0 <= k < len(t) - 1)
    for k in ks:
        edges = [int(t[k]), *sched.breakpoints(int(t[k]), int(t[k + 1])).tolist(), int(t[k + 1])]
        ref = np.zeros(6)
        for a, b in zip(edges[:-1], edges[1:]):
            _, idx, tau0 = sched.locate(np.array([a]))
            T = (b - a) / NS

            def comp(s, c, idx=idx, tau0=tau0):
                w_b, f_b = _rates(sched, site, idx, tau0 + np.atleast_1d(s))
                return (w_b if c < 3 else f_b)[0, c % 3]

            for c in range(6):
                ref[c] += integrate.quad(comp, 0.0, T, args=(c,), epsabs=1e-16, epsrel=1e-14,
                                         limit=200)[0]
        assert np.max(np.abs(dth[k] - ref[:3])) < TOL_DTH, k
        assert np.max(np.abs(dv[k] - ref[3:])) < TOL_DV, k


@pytest.mark.parametrize("accel_deg_s2, rate_deg_s, rate_hz", [(6.0, 12.0, 100.0),
                                                              (6.0, 12.0, 1.0),
                                                              (3000.0, 500.0, 1.0)])
def test_acceleration_limited_turns_use_exact_quadrature(accel_deg_s2, rate_deg_s, rate_hz):
    sched = yuan16(rate_deg_s=rate_deg_s, accel_deg_s2=accel_deg_s2)
    n = int(sched.cycle_s * rate_hz)
    t = sample_times_ns(rate_hz, 0, n + 1)
    dth, dv = Truth(sched, SITE).increments(t)
    ref_th, ref_v = _reference(sched, SITE, t)
    assert np.max(np.abs(dth - ref_th)) < TOL_DTH
    assert np.max(np.abs(dv - ref_v)) < TOL_DV


def test_sum_over_a_turn_is_the_turn_angle_plus_earth_rate():
    """Over the 15 s of turn 1 (+U, 180 deg) the z increments sum to pi + W sinL * 15 s."""
    sched = yuan16()
    t = sample_times_ns(100.0, 3000, 4501)         # 30 s .. 45 s
    dth, _ = truth_increments(sched, SITE, t)
    np.testing.assert_allclose(dth[:, 2].sum(),
                               np.pi + earth.OMEGA_IE * np.sin(SITE.lat_rad) * 15.0,
                               rtol=0, atol=1e-13)


def test_chunking_and_periodicity():
    sched = yuan16()
    tr = Truth(sched, SITE)
    t = sample_times_ns(100.0, 0, 20_001)
    whole = tr.increments(t)
    cuts = [0, 1, 2999, 3000, 3001, 4500, 12_345, 20_000]
    parts = [tr.increments(t[a:b + 1]) for a, b in zip(cuts[:-1], cuts[1:])]
    np.testing.assert_array_equal(np.concatenate([p[0] for p in parts]), whole[0])
    np.testing.assert_array_equal(np.concatenate([p[1] for p in parts]), whole[1])
    # 14 days later (a whole number of cycles) the same offsets give the same increments
    shift = sched.cycle_ns * (14 * 86400 // 720)
    later = tr.increments(t + shift)
    np.testing.assert_allclose(later[0], whole[0], rtol=0, atol=1e-18)
    np.testing.assert_allclose(later[1], whole[1], rtol=0, atol=1e-15)


def test_fixed_gimbal_is_constant_earth_rate_and_gravity():
    t = sample_times_ns(100.0, 0, 1001)
    dth, dv = truth_increments(none(), SITE, t)
    np.testing.assert_allclose(dth / 0.01, np.broadcast_to(earth.earth_rate_n(SITE.lat_rad),
                                                            dth.shape), rtol=1e-15, atol=0)
    np.testing.assert_allclose(dv[:, 2] / 0.01, earth.normal_gravity(SITE.lat_rad), rtol=1e-15)
    assert np.all(dv[:, :2] == 0.0)


def test_height_term_of_gravity():
    t = sample_times_ns(10.0, 0, 11)
    _, dv0 = truth_increments(none(), Site(36.0, 127.0, 0.0), t)
    _, dv1 = truth_increments(none(), Site(36.0, 127.0, 1000.0), t)
    # free-air gradient about 3.086e-6 s^-2: 1000 m lowers g by about 3.09 mm/s^2
    np.testing.assert_allclose((dv0 - dv1)[:, 2].sum(), 3.086e-3, rtol=3e-3)


def test_truth_state_is_the_moored_site():
    st = truth_state(SITE, [0, 10**9])
    assert st.lat_rad == pytest.approx(36.0 * DEG)
    assert np.all(st.vel_n == 0.0)
    np.testing.assert_array_equal(st.rot_n_vehicle, [[0, 0, 0, 1]] * 2)


def test_bad_time_arrays():
    tr = Truth(yuan16(), SITE)
    with pytest.raises(ValueError):
        tr.increments(np.array([0, 10, 10]))
    assert tr.increments(np.array([5]))[0].shape == (0, 3)


LEVER_M = np.array([0.12, -0.07, 0.05])


def _lever_reference(schedule, site, t_ns, r):
    """Lever-arm dv from the pointwise kinematics (full quaternion at every node), dense
    Gauss-Legendre, plus the velocity steps d(omega) x r at rate discontinuities."""
    x, w = np.polynomial.legendre.leggauss(16)
    edges = np.array(sorted(set(t_ns.tolist()) | set(
        schedule.breakpoints(int(t_ns[0]), int(t_ns[-1])).tolist())), dtype=np.int64)
    _, idx, tau = schedule.locate(edges[:-1])
    T = np.diff(edges) / NS
    taus = tau[:, None] + T[:, None] * 0.5 * (x[None, :] + 1.0)
    ii = np.repeat(idx[:, None], len(x), axis=1)
    _, rate, q = schedule.eval_pieces(ii, taus)
    axis = schedule.pieces.axis_i[ii]
    omega = axis * rate[..., None]
    alpha = axis * schedule.pieces.accel[ii][..., None]
    w_ie = quat_rotate(quat_conj(q), earth.earth_rate_n(site.lat_rad))
    v_rel = np.cross(omega, r)
    f = np.cross(omega, v_rel) + np.cross(alpha, r) + 2.0 * np.cross(w_ie, v_rel)
    dv = T[:, None] * np.einsum("mnj,n->mj", f, w / 2.0)
    owner = np.searchsorted(t_ns, edges[:-1], side="right") - 1
    out = np.zeros((len(t_ns) - 1, 3))
    np.add.at(out, owner, dv)
    # steps: every piece start in [t0, t1), rate after minus rate at the end of the piece before
    b = schedule.breakpoints(int(t_ns[0]) - 1, int(t_ns[-1]))
    b = b[b > 0]
    after = schedule.state(b)
    _, ib, _ = schedule.locate(b - 1)
    p = schedule.pieces
    _, rate_end, _ = schedule.eval_pieces(ib, (p.end_ns[ib] - p.start_ns[ib]) / NS)
    jump = after.omega_vi_i - p.axis_i[ib] * rate_end[:, None]
    np.add.at(out, np.searchsorted(t_ns, b, side="right") - 1, np.cross(jump, r))
    return out


@pytest.mark.parametrize("accel_deg_s2, rate_hz, offset_ns", [(None, 100.0, 0),
                                                              (None, 7.0, 1234),
                                                              (6.0, 100.0, 0)])
def test_lever_arm_matches_pointwise_kinematics(accel_deg_s2, rate_hz, offset_ns):
    sched = yuan16(accel_deg_s2=accel_deg_s2)
    n = int(sched.cycle_s * rate_hz)
    t = sample_times_ns(rate_hz, 0, n + 1) + offset_ns
    dth0, dv0 = Truth(sched, SITE).increments(t)
    dth, dv = Truth(sched, SITE, LEVER_M).increments(t)
    np.testing.assert_array_equal(dth, dth0)               # rigid block: rates unchanged
    ref = _lever_reference(sched, SITE, t, LEVER_M)
    assert np.max(np.abs((dv - dv0) - ref)) < TOL_DV
    # the terms are really there: centripetal w_R^2 |r| dt = 6e-5 m/s per 100 Hz sample
    assert np.max(np.abs(dv - dv0)) > 3e-5


def test_lever_arm_analytic_values_in_turn_1():
    """Turn 1 (+U about block z at attitude A) with r = (0.1, 0, 0): a velocity step of
    w_R r_x along y at 30 s and back at 45 s, centripetal -w_R^2 r_x along x between."""
    r = np.array([0.1, 0.0, 0.0])
    w_r = 12.0 * DEG
    t = sample_times_ns(100.0, 2990, 4511)
    _, dv0 = truth_increments(yuan16(), SITE, t)
    _, dv = Truth(yuan16(), SITE, r).increments(t)
    extra = dv - dv0
    k_start, k_end = 3000 - 2990, 4500 - 2990             # samples starting at 30 s, 45 s
    assert extra[k_start, 1] == pytest.approx(w_r * 0.1, rel=1e-3)
    assert extra[k_end, 1] == pytest.approx(-w_r * 0.1, rel=1e-3)
    inside = slice(k_start + 1, k_end)
    # Coriolis with Earth rate is 2 W |w x r| ~ 3e-6 m/s^2 against 4.4e-3: 1e-3 relative
    np.testing.assert_allclose(extra[inside, 0], -w_r**2 * 0.1 * 0.01, rtol=2e-3)
    assert np.all(extra[:k_start] == 0.0) and np.all(extra[k_end + 1:] == 0.0)


def test_lever_arm_chunking_invariance():
    sched = yuan16()
    tr = Truth(sched, SITE, LEVER_M)
    t = sample_times_ns(100.0, 0, 12_001)
    whole = tr.increments(t)[1]
    cuts = [0, 2999, 3000, 3001, 4500, 4501, 7500, 12_000]   # chunk edges on turn starts/ends
    parts = np.concatenate([tr.increments(t[a:b + 1])[1] for a, b in zip(cuts[:-1], cuts[1:])])
    np.testing.assert_array_equal(parts, whole)


# -- the per-cycle table (Truth.cache_cycle) ---------------------------------------------
# The table must reproduce the direct computation bit for bit (assert_array_equal): every
# operation of an increment depends on its interval only through the offset in the cycle
# (exact integer ns) and the length, so a later cycle repeats the same floating-point
# operations on the same operands. The lever-arm cases include the rate step at each
# cycle start (absent at t = 0, where the run starts at rest), the 7 Hz case a sample
# grid of unequal intervals (142857142 / 142857143 ns) that still closes on the cycle.

@pytest.mark.parametrize("lever, accel_deg_s2, rate_hz", [
    ((0.0, 0.0, 0.0), None, 100.0), (LEVER_M, None, 100.0), (LEVER_M, 6.0, 50.0),
    (LEVER_M, None, 7.0)])
def test_cycle_table_equals_the_direct_computation(lever, accel_deg_s2, rate_hz):
    sched = yuan16(accel_deg_s2=accel_deg_s2)
    cached, direct = Truth(sched, SITE, lever), Truth(sched, SITE, lever)
    assert cached.cache_cycle(rate_hz)
    n = int(round(sched.cycle_s * rate_hz))                # samples per cycle
    k_end = 3 * n + n // 3
    t = sample_times_ns(rate_hz, 0, k_end + 1)
    cuts = sorted({0, 1, n - 5, n, n + 1, 2 * n - 1, 2 * n + 777, k_end})
    for a, b in zip(cuts[:-1], cuts[1:]):
        for got, ref in zip(cached.increments(t[a:b + 1]), direct.increments(t[a:b + 1])):
            np.testing.assert_array_equal(got, ref)
    assert cached._tabulated(t[n + 3:2 * n + 9]) is not None        # the table was used
    # two weeks later, a chunk across a cycle boundary
    late = sample_times_ns(rate_hz, 1680 * n - 50, 1680 * n + n // 2)
    for got, ref in zip(cached.increments(late), direct.increments(late)):
        np.testing.assert_array_equal(got, ref)


def test_cycle_table_only_where_the_grid_repeats():
    # a cycle of 720.0048 s is no whole number of 10 ms samples: no table
    odd = Truth(yuan16(stop_s=30.0003), SITE)
    assert not odd.cache_cycle(100.0)
    assert not Truth(none(), SITE).cache_cycle(100.0)
    assert not Truth(yuan16(), SITE).cache_cycle(2000.0)    # over CYCLE_CACHE_MAX_SAMPLES
    # stamps off the table's grid (shifted by 1 ns) are computed directly
    cached, direct = Truth(yuan16(), SITE, LEVER_M), Truth(yuan16(), SITE, LEVER_M)
    assert cached.cache_cycle(100.0)
    t = sample_times_ns(100.0, 80_000, 90_001) + 1
    assert cached._tabulated(t) is None
    for got, ref in zip(cached.increments(t), direct.increments(t)):
        np.testing.assert_array_equal(got, ref)


def test_cycle_table_of_simultaneous_two_axis_turns():
    from rins_kinematics.schedule import builtin
    from rins_kinematics.two_axis import TwoAxisTruth, truth_for

    sched = builtin("dual-continuous")
    cached, direct = truth_for(sched, SITE), truth_for(sched, SITE)
    assert isinstance(cached, TwoAxisTruth) and cached.cache_cycle(100.0)
    n = int(round(sched.cycle_s * 100.0))
    t = sample_times_ns(100.0, n - 300, 4 * n + 123)
    for got, ref in zip(cached.increments(t), direct.increments(t)):
        np.testing.assert_array_equal(got, ref)


def test_cycle_stamps_give_the_schedule_attitude_bit_for_bit():
    from rins_kinematics.truth import CycleStamps

    sched = yuan16()
    tab = CycleStamps.build(sched.cycle_ns, 100.0, sched.rot_vehicle_imu)
    assert tab is not None and len(tab.off_ns) == 72_000
    t = sample_times_ns(100.0, 0, 3 * 72_000 + 500)        # from t = 0, across cycles
    np.testing.assert_array_equal(tab.lookup(t), sched.rot_vehicle_imu(t))
    some = t[::997][::-1].copy()                           # on the grid, not consecutive
    np.testing.assert_array_equal(tab.lookup(some), sched.rot_vehicle_imu(some))
    assert tab.lookup(t[:10] + 1) is None                  # off the grid
    assert CycleStamps.build(yuan16(stop_s=30.0003).cycle_ns, 100.0, sched.rot_vehicle_imu) is None
