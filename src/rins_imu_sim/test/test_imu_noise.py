"""Noise terms: Allan deviation against theory, quantization, seeds and chunking.

Statistics: the overlapping Allan variance of white noise at ``tau = m dt`` from N
samples has about ``1.5 N / m`` equivalent degrees of freedom, so the relative
1-sigma of the Allan *deviation* is about ``1 / sqrt(3 N / m)``. Each tolerance
below is stated with the sigma it corresponds to.
"""
import numpy as np
import pytest

from rins_common.site import Site
from rins_common.units import ARCSEC, DEG_H, DEG_H_RTH, DEG_RTH, MM_S, NS, UG_RTHZ
from rins_imu_sim.allan import allan_deviation, gauss_markov_adev
from rins_imu_sim.config import ImuConfig
from rins_imu_sim.model import ImuModel
from rins_imu_sim.timing import sample_times_ns
from rins_kinematics.schedule import yuan16
from rins_kinematics.truth import Truth


def _noise_record(imu, n):
    cfg = ImuConfig.from_dict(imu)
    t = sample_times_ns(cfg.rate_hz, 0, n + 1)
    z = np.zeros((n, 3))
    g, a, _ = ImuModel(cfg).measure(t, z, z)
    return g, a, 1.0 / cfg.rate_hz


def _slope(tau, adev):
    return np.polyfit(np.log(tau), np.log(adev), 1)[0]


def test_arw_and_vrw_allan_deviation_slope_and_level():
    arw, vrw = 0.001, 5.0
    n = 1_000_000                       # 10^4 s at 100 Hz
    g, a, dt = _noise_record({"rate_hz": 100.0, "seed": 4, "gyro": {"arw_deg_rth": arw},
                              "accel": {"vrw_ug_rthz": vrw}}, n)
    m = np.array([1, 3, 10, 30, 100])   # tau 0.01 .. 1 s: sigma(ADEV) <= 1/sqrt(3e4) = 0.6 %
    tau = m * dt
    for rec, level in ((g, arw * DEG_RTH), (a, vrw * UG_RTHZ)):
        adev = allan_deviation(rec, dt, m)            # (M, 3)
        # 5 % is more than 8 sigma of the estimate at the largest tau
        np.testing.assert_allclose(adev * np.sqrt(tau)[:, None], level, rtol=0.05)
        for axis in range(3):
            long_m = np.array([1, 10, 100, 1000])     # out to 10 s (sigma 1.8 %)
            s = _slope(long_m * dt, allan_deviation(rec[:, axis], dt, long_m))
            assert s == pytest.approx(-0.5, abs=0.03)


def test_white_noise_level_does_not_depend_on_the_sample_rate():
    """sigma(dtheta) = ARW sqrt(dt): the 1 s Allan deviation is the same at 10 and 400 Hz."""
    arw = 0.002
    for rate in (10.0, 400.0):
        n = int(5000 * rate)                           # 5000 s: N/m = 5000 at tau = 1 s
        g, _, dt = _noise_record({"rate_hz": rate, "seed": 9, "gyro": {"arw_deg_rth": arw}}, n)
        adev = allan_deviation(g, dt, [int(rate)])[0]
        # sigma(ADEV) = 1/sqrt(1.5e4) = 0.8 % per axis: 4 % is 5 sigma
        np.testing.assert_allclose(adev, arw * DEG_RTH, rtol=0.04)
        np.testing.assert_allclose(np.std(g, axis=0), arw * DEG_RTH * np.sqrt(dt), rtol=0.04)


def test_bias_instability_shows_its_flat_region():
    sigma, tau_c = 0.01, 100.0
    n = 1_000_000                                      # 10^6 s at 1 Hz = 10^4 tau_c
    g, a, dt = _noise_record({"rate_hz": 1.0, "seed": 2, "gyro": {
        "bias_instability_deg_h": sigma, "bias_instability_tau_s": tau_c},
        "accel": {"bias_instability_ug": 3.0, "bias_instability_tau_s": tau_c}}, n)
    m = np.array([30, 60, 100, 190, 300, 600, 1000])
    adev = allan_deviation(g, dt, m) / DEG_H           # (M, 3) deg/h
    theory = gauss_markov_adev(m * dt, sigma, tau_c)
    # N/m >= 1000 clusters: sigma(ADEV) < 3 %; 10 % is > 3 sigma on the mean of 3 axes
    np.testing.assert_allclose(adev.mean(axis=1), theory, rtol=0.10)
    # the plateau: between tau_c and 3 tau_c the log-slope is flat (theory: +0.06 .. -0.12)
    flat = (m >= 100) & (m <= 300)
    for axis in range(3):
        assert abs(_slope(m[flat] * dt, adev[flat, axis])) < 0.25
    # its height: the maximum of the theory is 0.62 sigma (at tau = 1.89 tau_c)
    assert np.max(theory) == pytest.approx(0.62 * sigma, rel=0.02)
    assert np.max(adev.mean(axis=1)) == pytest.approx(0.62 * sigma, rel=0.1)
    # the stationary process has the configured variance
    np.testing.assert_allclose(np.std(g, axis=0) / DEG_H, sigma, rtol=0.1)
    adev_a = allan_deviation(a, dt, m).mean(axis=1)
    np.testing.assert_allclose(adev_a, gauss_markov_adev(m * dt, 3.0 * 9.80665e-6, tau_c),
                               rtol=0.10)


def test_rate_random_walk_slope():
    k = 0.001                                           # deg/h/sqrt(h)
    n = 400_000
    g, _, dt = _noise_record({"rate_hz": 1.0, "seed": 5, "gyro": {"rrw_deg_h_rth": k}}, n)
    m = np.array([10, 30, 100, 300, 1000])
    adev = allan_deviation(g, dt, m).mean(axis=1)
    theory = k * DEG_H_RTH * np.sqrt(m * dt / 3.0)
    # random-walk ADEV estimates are poorer (edf ~ N/m): 15 % is about 3 sigma at m = 1000
    np.testing.assert_allclose(adev, theory, rtol=0.15)
    assert _slope(m * dt, adev) == pytest.approx(0.5, abs=0.07)


def test_quantization_never_accumulates_over_a_day():
    """Pulses of 1 arcsec and 0.1 mm/s: over 24 h at 100 Hz (8.64 M samples, yuan16) the
    running sum of the outputs stays within half a pulse of the running true sum."""
    q_g, q_a = 1.0 * ARCSEC, 0.1 * MM_S
    cfg = ImuConfig.from_dict({"gyro": {"pulse_weight_arcsec": 1.0},
                               "accel": {"pulse_weight_mm_s": 0.1}})
    model = ImuModel(cfg)
    truth = Truth(yuan16(), Site())
    chunk = 864_000
    s_true = np.zeros(6)
    s_out = np.zeros(6)
    worst = np.zeros(6)
    for c in range(10):
        t = sample_times_ns(100.0, c * chunk, (c + 1) * chunk + 1)
        dth, dv = truth.increments(t)
        g, a, _ = model.measure(t, dth, dv)
        if c == 0:   # outputs are whole pulses
            np.testing.assert_allclose(g / q_g, np.round(g / q_g), rtol=0, atol=1e-6)
            np.testing.assert_allclose(a / q_a, np.round(a / q_a), rtol=0, atol=1e-6)
        run_true = s_true + np.cumsum(np.hstack([dth, dv]), axis=0)
        run_out = s_out + np.cumsum(np.hstack([g, a]), axis=0)
        worst = np.maximum(worst, np.max(np.abs(run_out - run_true), axis=0))
        s_true, s_out = run_true[-1], run_out[-1]
    # half a pulse, plus the rounding of the running float sums (sum of |x| ~ 1e3 rad, m/s)
    assert np.all(worst[:3] <= 0.5 * q_g + 1e-9)
    assert np.all(worst[3:] <= 0.5 * q_a + 1e-9)
    assert np.all(worst[:3] > 0.3 * q_g)      # the quantizer is really on


NAVGRADE_LIKE = {
    "seed": 21,
    "gyro": {"bias_deg_h": [0.003, -0.002, 0.001], "bias_sigma_deg_h": 0.003,
             "scale_factor_ppm": [2, 3, -1], "scale_factor_asymmetry_ppm": [0.5, 0.5, 0.5],
             "misalignment_arcsec": {"xy": 3, "xz": -2, "zx": 4}, "arw_deg_rth": 0.0007,
             "bias_instability_deg_h": 0.001, "bias_instability_tau_s": 1800.0,
             "rrw_deg_h_rth": 1e-4, "pulse_weight_arcsec": 0.5,
             "dynamic_misalignment_arcsec_per_deg_s": {"xz": 0.05},
             "g_sensitivity_deg_h_per_g": [1e-4, 1e-4, 1e-4],
             "bias_tc_deg_h_per_degc": [1e-4, 1e-4, 1e-4]},
    "accel": {"bias_ug": [30, -20, 10], "bias_sigma_ug": 20, "scale_factor_ppm": [40, 30, 20],
              "quadratic_ug_per_g2": [5, 5, 5], "misalignment_arcsec": {"yz": 5},
              "vrw_ug_rthz": 5.0, "bias_instability_ug": 3.0, "pulse_weight_mm_s": 0.05,
              "bias_tc_ug_per_degc": [1, 1, 1]},
    "temperature": {"warmup_rise_degc": 10.0, "daily_amplitude_degc": 2.0,
                    "reference_degc": 30.0},
}


def _run(cfg, t, truth, cuts):
    model = ImuModel(cfg)
    parts = [model.measure(t[a:b + 1], truth[0][a:b], truth[1][a:b])
             for a, b in zip(cuts[:-1], cuts[1:])]
    return [np.concatenate([p[i] for p in parts]) for i in range(3)]


def test_same_seed_bit_identical_any_chunking_different_seed_differs():
    cfg = ImuConfig.from_dict(NAVGRADE_LIKE)
    t = sample_times_ns(100.0, 0, 30_001)
    truth = Truth(yuan16(), Site()).increments(t)
    whole = _run(cfg, t, truth, [0, 30_000])
    chunked = _run(cfg, t, truth, [0, 1, 2, 999, 3000, 3001, 17_777, 30_000])
    for w, c in zip(whole, chunked):
        np.testing.assert_array_equal(w, c)
    other = _run(ImuConfig.from_dict({**NAVGRADE_LIKE, "seed": 22}), t, truth, [0, 30_000])
    assert not np.array_equal(other[0], whole[0]) and not np.array_equal(other[1], whole[1])
    np.testing.assert_array_equal(other[2], whole[2])   # temperature is not random
    # before quantization every single value differs
    raw = {**NAVGRADE_LIKE, "gyro": {**NAVGRADE_LIKE["gyro"], "pulse_weight_arcsec": 0.0},
           "accel": {**NAVGRADE_LIKE["accel"], "pulse_weight_mm_s": 0.0}}
    r21 = _run(ImuConfig.from_dict(raw), t, truth, [0, 30_000])
    r22 = _run(ImuConfig.from_dict({**raw, "seed": 22}), t, truth, [0, 30_000])
    assert np.all(r21[0] != r22[0]) and np.all(r21[1] != r22[1])
    for w, c in zip(r21, _run(ImuConfig.from_dict(raw), t, truth, [0, 7, 30_000])):
        np.testing.assert_array_equal(w, c)


def test_noise_streams_are_independent_of_each_other():
    """Turning VRW on does not change the gyro output (one generator per source)."""
    t = sample_times_ns(100.0, 0, 1001)
    z = np.zeros((1000, 3))
    g1, _, _ = ImuModel(ImuConfig.from_dict({"seed": 3, "gyro": {"arw_deg_rth": 0.001}})
                        ).measure(t, z, z)
    g2, a2, _ = ImuModel(ImuConfig.from_dict({"seed": 3, "gyro": {"arw_deg_rth": 0.001},
                                              "accel": {"vrw_ug_rthz": 5.0,
                                                        "bias_sigma_ug": 9.0}})
                         ).measure(t, z, z)
    np.testing.assert_array_equal(g1, g2)
    assert np.all(a2 != 0.0)


def test_white_noise_psd_for_the_message_covariances():
    m = ImuModel(ImuConfig.from_dict({"gyro": {"arw_deg_rth": 0.001},
                                      "accel": {"vrw_ug_rthz": 5.0}}))
    arw2, vrw2 = m.white_noise_psd()
    assert arw2 == pytest.approx((0.001 * DEG_RTH) ** 2)
    assert vrw2 == pytest.approx((5.0 * UG_RTHZ) ** 2)
    assert NS == 10**9


def test_compiled_kernels_equal_the_interpreted_reference(monkeypatch):
    """numba-compiled and plain-Python kernels (rins_common.jit) give the same numbers."""
    import rins_imu_sim.model as model_mod
    import rins_kinematics.truth as truth_mod

    if not hasattr(model_mod._kernel, "py_func"):
        pytest.skip("numba not in use (RINS_NO_JIT or not installed): nothing to compare")
    cfg = ImuConfig.from_dict(NAVGRADE_LIKE)
    t = sample_times_ns(100.0, 2900, 3201)              # across the start of turn 1
    compiled = Truth(yuan16(), Site()).increments(t)
    out_c = ImuModel(cfg).measure(t, *compiled)
    monkeypatch.setattr(model_mod, "_kernel", model_mod._kernel.py_func)
    monkeypatch.setattr(truth_mod, "_combine", truth_mod._combine.py_func)
    interpreted = Truth(yuan16(), Site()).increments(t)
    out_i = ImuModel(cfg).measure(t, *interpreted)
    for c, i in zip(compiled, interpreted):
        np.testing.assert_array_equal(c, i)
    for c, i in zip(out_c, out_i):
        # IEEE arithmetic without fast-math: identical up to libm's exp/sin (<= 1 ulp)
        np.testing.assert_allclose(c, i, rtol=1e-15, atol=0)


def test_kernel_draws_numpys_exact_sequence_per_stream():
    """The kernel draws its standard normals itself (numba's Generator support); they
    are exactly ``standard_normal((n, 3))`` of the stream's generator, chunk after chunk:
    ARW alone with zero truth gives ``arw sqrt(dt) n_k`` to the bit."""
    from rins_imu_sim.model import STREAMS

    cfg = ImuConfig.from_dict({"seed": 11, "gyro": {"arw_deg_rth": 0.001},
                               "accel": {"vrw_ug_rthz": 5.0}})
    streams = np.random.SeedSequence(11).spawn(len(STREAMS))
    ref = {name: np.random.Generator(np.random.PCG64(streams[STREAMS[name]]))
           for name in ("gyro_arw", "accel_vrw")}
    model = ImuModel(cfg)
    dt = 0.01
    k = 0
    for n in (1, 2, 1000, 5):
        t = sample_times_ns(100.0, k, k + n + 1)
        k += n
        z = np.zeros((n, 3))
        g, a, _ = model.measure(t, z, z, errors_only=True)
        np.testing.assert_array_equal(
            g, 0.001 * DEG_RTH * np.sqrt(dt) * ref["gyro_arw"].standard_normal((n, 3)))
        np.testing.assert_array_equal(
            a, 5.0 * UG_RTHZ * np.sqrt(dt) * ref["accel_vrw"].standard_normal((n, 3)))
