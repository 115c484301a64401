"""The deterministic error terms of eqs. 3-4 (and the added ones) on the real motion.

Errors are read with ``errors_only=True`` (formed directly, not as measured - true,
so a 1e-12 relative check is not limited by the rounding of the large true value).
"""
import numpy as np
import pytest
import yaml
from scipy import integrate

from rins_common import earth
from rins_common.config import MISALIGNMENT_KEYS
from rins_common.rotation import quat_rotate
from rins_common.site import Site
from rins_common.units import ARCSEC, DEG_H, DEG_S, G0, NS, PPM, UG
from rins_imu_sim.config import ImuConfig
from rins_imu_sim.model import ImuModel, resolve_constants, temperature_degc
from rins_imu_sim.timing import sample_times_ns
from rins_kinematics.schedule import PHASE_STOP, PHASE_TURN, yuan16
from rins_kinematics.truth import Truth, rot_n_imu

SITE = Site(36.0, 127.0, 0.0)
SCHED = yuan16()
RATE = 100.0
T_CYCLE = sample_times_ns(RATE, 0, 72_001)
TRUTH = Truth(SCHED, SITE).increments(T_CYCLE)
W_R = 12.0 * DEG_S

#: diag(C_b^n) at stops 1..8 (turntable issue; Table 1): stops 9..16 repeat them.
STOP_DIAG = [(1, 1, 1), (-1, -1, 1), (-1, 1, -1), (1, -1, -1),
             (1, 1, 1), (1, -1, -1), (-1, 1, -1), (-1, -1, 1)]


def _model(**imu):
    return ImuModel(ImuConfig.from_dict(imu))


def _errors(model, t=T_CYCLE, truth=TRUTH):
    return model.measure(t, truth[0], truth[1], errors_only=True)


def _phase_masks(t):
    """Samples wholly inside a stop / wholly inside a turn (both ends in the same phase)."""
    s0, s1 = SCHED.state(t[:-1]), SCHED.state(t[1:] - 1)
    same = s0.step == s1.step
    return (same & (s0.phase == PHASE_STOP) & (s1.phase == PHASE_STOP),
            same & (s0.phase == PHASE_TURN) & (s1.phase == PHASE_TURN), s0)


def test_error_free_output_is_the_truth_bit_for_bit():
    m = ImuModel(ImuConfig())
    g, a, temp = m.measure(T_CYCLE, *TRUTH)
    np.testing.assert_array_equal(g, TRUTH[0])
    np.testing.assert_array_equal(a, TRUTH[1])
    np.testing.assert_allclose(temp, 20.0, rtol=0, atol=0)


def test_bias_rotated_to_local_level_shows_table1_signs_at_every_stop():
    b = np.array([0.01, -0.02, 0.03])
    err, _, _ = _errors(_model(gyro={"bias_deg_h": b.tolist()}))
    stop, _, st = _phase_masks(T_CYCLE)
    dt = np.diff(T_CYCLE) / NS
    err_n = quat_rotate(rot_n_imu(SCHED, SITE, T_CYCLE[:-1]), err / dt[:, None])
    expect = np.array([STOP_DIAG[(k - 1) % 8] for k in st.step]) * b * DEG_H
    # a stop attitude is exact (snapped quaternion); the rotation rounds at 1e-16 relative
    np.testing.assert_allclose(err_n[stop], expect[stop], rtol=1e-12, atol=1e-12 * DEG_H)
    assert stop.sum() == 16 * 30 * 100            # every stop sample checked


def _table2(step, t, g):
    """Kim 2018 Table 2: gyro error in (e, n, u) during rotation `step` at local time t,
    for scale factors g['xx'], g['zz'] and misalignments g['xz'], g['yz'], g['yx'], g['zx']."""
    c, s = np.cos(W_R * t), np.sin(W_R * t)
    xz, yz, zz, xx, yx, zx = (g[k] for k in ("xz", "yz", "zz", "xx", "yx", "zx"))
    rows = {
        1: (c * xz - s * yz, s * xz + c * yz, zz),
        2: (xx + 0 * c, c * yx + s * zx, s * yx - c * zx),
        3: (-c * xz + s * yz, s * xz + c * yz, -zz + 0 * c),
        4: (-xx + 0 * c, c * yx + s * zx, -s * yx + c * zx),
        5: (-xx + 0 * c, -c * yx - s * zx, s * yx - c * zx),
        6: (c * xz - s * yz, -s * xz - c * yz, -zz + 0 * c),
        7: (xx + 0 * c, -c * yx - s * zx, -s * yx + c * zx),
        8: (-c * xz + s * yz, -s * xz - c * yz, zz + 0 * c),
        9: (-c * xz - s * yz, s * xz - c * yz, -zz + 0 * c),
        10: (-xx + 0 * c, -c * yx + s * zx, s * yx + c * zx),
        11: (c * xz + s * yz, s * xz - c * yz, zz + 0 * c),
        12: (xx + 0 * c, -c * yx + s * zx, -s * yx - c * zx),
        13: (xx + 0 * c, c * yx - s * zx, s * yx + c * zx),
        14: (-c * xz - s * yz, -s * xz + c * yz, zz + 0 * c),
        15: (-xx + 0 * c, c * yx - s * zx, -s * yx - c * zx),
        16: (c * xz + s * yz, -s * xz + c * yz, -zz + 0 * c),
    }
    return W_R * np.stack(np.broadcast_arrays(*rows[step]), axis=-1)


def test_scale_factor_and_misalignment_in_turns_equal_table2():
    """Table 2, every rotation 1..16, on the gimbal-rate increments (the table leaves out
    Earth rate): C_b^n (K + dC) omega_vb, with omega_vb constant in the block in a turn."""
    g = {"xz": 5.0 * ARCSEC, "yz": -3.0 * ARCSEC, "yx": 4.0 * ARCSEC, "zx": -2.0 * ARCSEC,
         "xx": 7.0 * PPM, "zz": -9.0 * PPM}
    mis = {"xz": 5.0, "yz": -3.0, "yx": 4.0, "zx": -2.0, "xy": 0.0, "zy": 0.0}
    model = _model(gyro={"misalignment_arcsec": mis, "scale_factor_ppm": [7.0, 0.0, -9.0]})
    _, turn, st = _phase_masks(T_CYCLE)
    dt = np.diff(T_CYCLE) / NS
    gimbal = st.omega_vi_i * dt[:, None]
    gimbal[~turn] = 0.0
    err, _, _ = model.measure(T_CYCLE, gimbal, np.zeros_like(gimbal), errors_only=True)
    # the rate error is constant in the block during a turn: rotate it at the sample start
    err_n = quat_rotate(rot_n_imu(SCHED, SITE, T_CYCLE[:-1]), err / dt[:, None])
    turn_start = (45 * st.step - 15) * NS            # turn k starts at 45 k - 15 s
    local_t = (T_CYCLE[:-1] - turn_start) / NS
    expect = np.zeros_like(err_n)
    for k in range(1, 17):
        sel = turn & (st.step == k)
        expect[sel] = _table2(k, local_t[sel], g)
    scale = W_R * 5.0 * ARCSEC
    np.testing.assert_allclose(err_n[turn], expect[turn], rtol=0, atol=1e-12 * scale)
    assert turn.sum() == 16 * 1500


def test_gsf_xz_on_the_x_gyro_during_yaw_turns():
    """Gsf_xz omega on the block x gyro, on the full truth (Earth rate included), 1e-12 rel."""
    gsf = 5.0
    err, _, _ = _errors(_model(gyro={"misalignment_arcsec": {"xz": gsf}}))
    _, turn, st = _phase_masks(T_CYCLE)
    yaw = turn & np.isin(st.step, [1, 3, 6, 8, 9, 11, 14, 16])
    np.testing.assert_allclose(err[yaw, 0], gsf * ARCSEC * TRUTH[0][yaw, 2], rtol=1e-12)
    assert np.all(err[:, 1:] == 0.0)
    # and is Table 2's +-Gsf_xz w_R with the sign of the turn about block z; the Earth
    # rate's block-z component adds at most W sin(L) / w_R = 2.05e-4 relative
    sense = np.sign(st.omega_vi_i[yaw, 2])
    np.testing.assert_allclose(err[yaw, 0], sense * gsf * ARCSEC * W_R * 0.01, rtol=2.1e-4)


def test_scale_factor_asymmetry_follows_the_sign_of_the_interval_rate():
    err, _, _ = _errors(_model(gyro={"scale_factor_ppm": [0.0, 0.0, 10.0],
                                     "scale_factor_asymmetry_ppm": [0.0, 0.0, 4.0]}))
    x = TRUTH[0][:, 2]
    expect = np.where(x > 0, 12.0, 8.0) * PPM * x
    np.testing.assert_allclose(err[:, 2], expect, rtol=1e-14)


def test_dynamic_misalignment_and_g_sensitivity():
    d = 0.2     # arcsec per deg/s
    gs = 0.05   # deg/h per g
    err, _, _ = _errors(_model(gyro={
        "dynamic_misalignment_arcsec_per_deg_s": {"xz": d},
        "g_sensitivity_deg_h_per_g": [0.0, 0.0, gs],
        "g_sensitivity_cross_deg_h_per_g": {"yz": 2 * gs}}))
    dt = np.diff(T_CYCLE) / NS
    wz = TRUTH[0][:, 2] / dt
    np.testing.assert_allclose(err[:, 0], d * ARCSEC / DEG_S * np.abs(wz) * wz * dt, rtol=1e-13)
    # at stop 1 (attitude A) block z is up: f_z = +g, so the z gyro sees gs * g / g0
    g_local = earth.normal_gravity(SITE.lat_rad)
    np.testing.assert_allclose(err[:2999, 2] / dt[:2999], gs * DEG_H * g_local / G0,
                               rtol=1e-13)
    np.testing.assert_allclose(err[:2999, 1], 2 * err[:2999, 2], rtol=1e-13)
    # 12 deg/s: the dynamic misalignment adds 2.4 arcsec to Gsf_xz during yaw turns
    assert np.max(np.abs(err[:, 0])) == pytest.approx(d * 12 * ARCSEC * W_R * 0.01, rel=1e-3)


def test_accelerometer_terms():
    err_g, err_a, _ = _errors(_model(accel={
        "bias_ug": [10.0, -20.0, 30.0], "scale_factor_ppm": [0.0, 0.0, 40.0],
        "scale_factor_asymmetry_ppm": [0.0, 0.0, 10.0], "quadratic_ug_per_g2": [0.0, 0.0, 5.0],
        "misalignment_arcsec": {"xz": 3.0, "zy": 1.0}}))
    assert np.all(err_g == 0.0)
    dt = np.diff(T_CYCLE) / NS
    dv = TRUTH[1]
    f = dv / dt[:, None]
    expect_x = 10.0 * UG * dt + 3.0 * ARCSEC * dv[:, 2]
    expect_z = (30.0 * UG * dt + np.where(dv[:, 2] > 0, 45.0, 35.0) * PPM * dv[:, 2]
                + 5.0 * UG * (f[:, 2] / G0) ** 2 * dt + 1.0 * ARCSEC * dv[:, 1])
    np.testing.assert_allclose(err_a[:, 0], expect_x, rtol=1e-12)
    np.testing.assert_allclose(err_a[:, 2], expect_z, rtol=1e-12)
    np.testing.assert_allclose(err_a[:, 1], -20.0 * UG * dt, rtol=1e-13)


def test_accel_bias_rotated_to_local_level_shows_table1_signs():
    b = np.array([20.0, 30.0, -40.0])
    _, err, _ = _errors(_model(accel={"bias_ug": b.tolist()}))
    stop, _, st = _phase_masks(T_CYCLE)
    dt = np.diff(T_CYCLE) / NS
    err_n = quat_rotate(rot_n_imu(SCHED, SITE, T_CYCLE[:-1]), err / dt[:, None])
    expect = np.array([STOP_DIAG[(k - 1) % 8] for k in st.step]) * b * UG
    np.testing.assert_allclose(err_n[stop], expect[stop], rtol=1e-12, atol=1e-12 * UG)


def test_temperature_model_and_coefficients():
    temp = {"ambient_degc": 20.0, "warmup_rise_degc": 15.0, "warmup_tau_s": 900.0,
            "daily_amplitude_degc": 3.0, "daily_period_s": 7200.0, "reference_degc": 35.0}
    rate = 10.0
    t = sample_times_ns(rate, 0, 36_001)                   # one hour
    z = np.zeros((len(t) - 1, 3))
    m = _model(rate_hz=rate, temperature=temp, gyro={"bias_tc_deg_h_per_degc": [0.001, 0, 0]},
               accel={"bias_tc_ug_per_degc": [0, 0, 2.0]})
    g, a, temp_out = m.measure(t, z, z, errors_only=True)
    cfg = m.config.temperature
    np.testing.assert_allclose(temp_out, temperature_degc(cfg, t[1:]), rtol=0, atol=1e-12)
    # switched on at ambient: after 0.1 s, 15 (0.1 / 900) + 3 sin(2 pi 0.1 / 7200) above
    assert temp_out[0] - 20.0 == pytest.approx(15 * 0.1 / 900 + 3 * 2 * np.pi * 0.1 / 7200,
                                               rel=1e-3)
    # the bias follows the interval-mean temperature: its sum is the integral of T - T_ref

    def temp_at(s):
        return float(temperature_degc(cfg, np.array([round(s * NS)]))[0]) - 35.0

    ref = integrate.quad(temp_at, 0.0, 3600.0, limit=500, epsabs=1e-9)[0]
    assert g[:, 0].sum() == pytest.approx(0.001 * DEG_H * ref, rel=1e-9)
    assert a[:, 2].sum() == pytest.approx(2.0 * UG * ref, rel=1e-9)


def test_random_constants_are_drawn_from_the_seed_and_reproducible():
    cfg = {"gyro": {"bias_deg_h": [0.003, 0, 0], "bias_sigma_deg_h": 0.002,
                    "misalignment_sigma_arcsec": 3.0},
           "accel": {"bias_sigma_ug": 30.0}}
    eff = [resolve_constants(ImuConfig.from_dict({**cfg, "seed": s})) for s in range(300)]
    bx = np.array([e.gyro.bias_deg_h[0] for e in eff])
    # 300 draws: the sample mean is within 4 sigma/sqrt(300), the sample std within 20 %
    assert abs(bx.mean() - 0.003) < 4 * 0.002 / np.sqrt(300)
    assert np.std(bx) == pytest.approx(0.002, rel=0.2)
    mis = np.array([[e.gyro.misalignment_arcsec[k] for k in MISALIGNMENT_KEYS] for e in eff])
    assert np.std(mis) == pytest.approx(3.0, rel=0.1)
    assert eff[0].gyro.bias_sigma_deg_h == 0.0 and eff[0].accel.bias_sigma_ug == 0.0
    same = resolve_constants(ImuConfig.from_dict({**cfg, "seed": 7}))
    assert same == eff[7]
    # switching another term's sigma on does not change this term's draw
    other = resolve_constants(ImuConfig.from_dict(
        {**cfg, "seed": 7, "accel": {"bias_sigma_ug": 30.0, "scale_factor_sigma_ppm": 5.0}}))
    assert other.gyro.bias_deg_h == same.gyro.bias_deg_h
    assert other.accel.bias_ug == same.accel.bias_ug


def test_effective_yaml_reproduces_the_run_exactly():
    cfg = ImuConfig.from_dict({"seed": 11, "gyro": {"bias_sigma_deg_h": 0.003,
                                                    "arw_deg_rth": 0.001},
                               "accel": {"misalignment_sigma_arcsec": 4.0, "vrw_ug_rthz": 5.0}})
    m1 = ImuModel(cfg)
    fields = m1.error_model_fields()
    m2 = ImuModel(ImuConfig.from_dict(yaml.safe_load(fields["yaml"])))
    t = T_CYCLE[:5001]
    tr = (TRUTH[0][:5000], TRUTH[1][:5000])
    out1, out2 = m1.measure(t, *tr), m2.measure(t, *tr)
    for x1, x2 in zip(out1, out2):
        np.testing.assert_array_equal(x1, x2)
    assert fields["gyro_bias_deg_h"] == list(m1.effective.gyro.bias_deg_h)
    assert fields["gyro_bias_deg_h"][0] != 0.0
    assert len(fields["accel_misalignment_arcsec"]) == 6 and fields["seed"] == 11


def test_chunks_must_be_consecutive():
    m = ImuModel(ImuConfig())
    m.measure(T_CYCLE[:11], TRUTH[0][:10], TRUTH[1][:10])
    with pytest.raises(ValueError, match="consecutive"):
        m.measure(T_CYCLE[11:21], TRUTH[0][11:20], TRUTH[1][11:20])
    with pytest.raises(ValueError, match="shapes"):
        m.measure(T_CYCLE[10:21], TRUTH[0][:5], TRUTH[1][:5])


def test_linear_error_matrices_reproduce_measure():
    """``A = [b | diag(s) + Gsf]`` per sensor: ``A (dt, increment)`` equals the kernel's
    ``errors_only`` output for a configuration of biases, scale factors and misalignments
    (random increments at 100 Hz, rates to 30 deg/s): to 1e-18 rad / m/s (rounding of
    1e-9-sized errors); and any other term is refused by name."""
    cfg = ImuConfig.from_dict({
        "rate_hz": 100.0,
        "gyro": {"bias_deg_h": [0.01, -0.02, 0.03], "scale_factor_ppm": [5, -3, 2],
                 "misalignment_arcsec": {"xy": 3, "xz": -5, "yx": 2, "yz": 4, "zx": -1,
                                         "zy": 6}},
        "accel": {"bias_ug": [30, -20, 25], "scale_factor_ppm": [40, -30, 50],
                  "misalignment_arcsec": {"xy": 5, "xz": -4, "yx": 3, "yz": 4, "zx": -5,
                                          "zy": 3}}})
    model = ImuModel(cfg)
    A_g, A_a = model.linear_error_matrices()
    rng = np.random.default_rng(5)
    t = sample_times_ns(100.0, 0, 1001)
    dt = np.diff(t) / NS
    dth = rng.uniform(-0.005, 0.005, (1000, 3))
    dv = rng.uniform(-0.1, 0.1, (1000, 3))
    eg, ea, _ = model.measure(t, dth, dv, errors_only=True)
    x_g = np.concatenate([dt[:, None], dth], axis=1)
    x_a = np.concatenate([dt[:, None], dv], axis=1)
    assert np.abs(x_g @ A_g.T - eg).max() < 1e-18
    assert np.abs(x_a @ A_a.T - ea).max() < 1e-17
    assert A_g[0, 3] == pytest.approx(-5 * ARCSEC) and A_a[1, 0] == pytest.approx(-20 * UG)
    with pytest.raises(ValueError, match="asymmetry"):
        ImuModel(ImuConfig.from_dict({"gyro": {"scale_factor_asymmetry_ppm": [1, 0, 0]}})
                 ).linear_error_matrices()
