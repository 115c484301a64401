"""The batch engine: chunking invariance, accuracy through the batch path, outputs bag."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from numpy.testing import assert_allclose

from rins_common import earth
from rins_common.units import DEG_H, NS
from rins_tools.batch import BatchEngine, simulate, wire_increments
from rins_tools.scenario import load_scenario


def test_chunk_size_does_not_change_the_numbers():
    # every error term and noise on: each sequential state (noise generators, Gauss-Markov
    # biases, quantization remainders, coning/sculling memory) must be carried across chunks
    sc = load_scenario("navgrade", [], "20min")
    a = simulate(sc, chunk_samples=1 << 17)
    b = simulate(sc, chunk_samples=7777)   # odd size: boundaries fall inside turns
    assert a.chunks == 1 and b.chunks > 10
    assert_allclose(b.t_ns, a.t_ns, rtol=0, atol=0)
    for key in ("lat_error_m", "lon_error_m", "radial_error_m", "heading_error_rad"):
        ref = getattr(a.errors, key)
        # 1e-12 of the peak: the same operations in the same order up to vectorisation
        assert_allclose(getattr(b.errors, key), ref, rtol=0,
                        atol=1e-12 * max(1.0, np.max(np.abs(ref))))


def test_sample_and_output_counts_are_exact():
    sc = load_scenario("ideal", ["imu.rate_hz=50", "ins.output_rate_hz=2"], "10min")
    r = simulate(sc, chunk_samples=1000)
    assert r.imu_samples == 600 * 50
    assert len(r.t_ns) == 600 * 2
    assert r.t_ns[0] == NS // 2 and r.t_ns[-1] == 600 * NS
    assert r.errors.imu_samples[-1] == 600 * 50
    assert r.errors.imu_samples[0] == 25


def test_wire_round_trip_is_what_the_ins_node_sees():
    # the IMU node publishes dtheta/dt; the INS multiplies by dt: at most one rounding
    t = np.array([0, 10_000_000, 20_000_000, 30_000_001], dtype=np.int64)
    dth = np.array([[1e-3, -2e-7, 3e-9]] * 3)
    w, _ = wire_increments(t, dth, dth)
    assert_allclose(w, dth, rtol=2.3e-16, atol=0)


def test_ideal_floor_through_the_batch_path():
    # no sensor error, yuan16: the numerical floor. The issue asks < 0.05 m over 24 h
    # (bench/bench_batch.py); over 2 h the strapdown floor measured here is ~3e-4 m,
    # so 5 mm leaves an order of magnitude of margin and still fails on any real error
    # (a 1e-5 deg/h bias alone gives ~0.02 m in 2 h without rotation).
    r = simulate(load_scenario("ideal", [], "2h"))
    assert np.max(r.errors.radial_error_m) < 5e-3


def test_fixed_gimbal_bias_follows_the_classical_closed_form():
    # paper eq. 16 for an east gyro bias eps_E on a fixed platform:
    #   dL = -eps_E (sin(W t)/W - sin(ws t) cos(W sinL t)/ws)    [rad of latitude]
    # Eq. 16 neglects the coupling through the azimuth error (order W/ws ~ 6 % of the
    # Schuler term over hours); over 4 h the simulation must agree within 2 % of the peak.
    sc = load_scenario("paper-fig2-fixed", [], "4h")
    r = simulate(sc)
    t = r.t_ns / NS
    lat = sc.site.lat_rad
    rm_h, rn_h = earth.principal_radii(lat, sc.site.height_m)
    g = earth.normal_gravity(lat, sc.site.height_m)
    w_s = np.sqrt(g / np.sqrt(rm_h * rn_h))
    w = earth.OMEGA_IE
    eps = 0.01 * DEG_H
    d_lat = -eps * (np.sin(w * t) / w - np.sin(w_s * t) * np.cos(w * np.sin(lat) * t) / w_s)
    expected_m = d_lat * rm_h
    peak = np.max(np.abs(expected_m))
    assert peak > 2000.0   # ~0.3 of eps/W R after 4 h: a real signal, not numerical noise
    assert np.max(np.abs(r.errors.lat_error_m - expected_m)) < 0.02 * peak


def test_batch_command_writes_summary_and_a_bag_report_can_read(tmp_path):
    out = tmp_path / "bag"
    js = tmp_path / "s.json"
    proc = subprocess.run(
        [sys.executable, "-m", "rins_tools.cli", "batch", "--scenario", "paper-fig3",
         "--duration", "5min", "--set", "imu.rate_hz=20", "--out", str(out), "--json", str(js)],
        capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    s = json.loads(js.read_text())
    assert s["mode"] == "batch" and s["samples"] == {"imu": 6000, "gimbal": 6000, "fix": 300}
    assert s["lost_samples"] == 0
    from rins_tools.bag import Bag
    with Bag(out) as bag:
        assert bag.count("/rins/ins/error") == 300
        assert bag.count("/rins/gimbal/state") == 300
        assert bag.count("/rins/scenario") == 1
        errors = [m for _, _, m in bag.messages(["/rins/ins/error"])]
    last = errors[-1]
    assert last.lat_error_m == pytest.approx(s["lat_error_m"]["final"], rel=1e-12)


def test_existing_out_dir_is_refused(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "rins_tools.cli", "batch", "--duration", "10s",
         "--out", str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert "already exists" in proc.stderr and "Traceback" not in proc.stderr


def test_engine_counts_samples_of_the_duration():
    sc = load_scenario("ideal", ["imu.rate_hz=3"], "10s")
    assert BatchEngine(sc).n_samples == 30


def test_cycle_table_leaves_every_number_unchanged(monkeypatch):
    # navgrade (lever arm, every error term, noise) over 2.5 cycles of yuan16 with and
    # without Truth's per-cycle table: equal to the bit (the table holds the very same
    # increments, see test_kinematics_truth), through the IMU model, the wire and the INS
    from rins_kinematics.truth import Truth

    sc = load_scenario("navgrade", [], "30min")
    engine = BatchEngine(sc, chunk_samples=50_000)
    assert engine.truth._table is not None
    tabled = simulate(sc, engine=engine)
    monkeypatch.setattr(Truth, "cache_cycle", lambda self, rate_hz: False)
    direct = simulate(sc, chunk_samples=50_000)
    for key in tabled.errors.fields:
        np.testing.assert_array_equal(getattr(tabled.errors, key), getattr(direct.errors, key))


def test_wire_round_trip_in_place_is_the_same_arithmetic():
    rng = np.random.default_rng(4)
    t = np.cumsum(rng.integers(9_000_000, 11_000_000, 501)).astype(np.int64)
    dth, dv = rng.standard_normal((500, 3)) * 1e-4, rng.standard_normal((500, 3)) * 0.1
    dt = (np.diff(t) / NS)[:, None]
    ref_th, ref_v = (dth / dt) * dt, (dv / dt) * dt         # what the node and the INS do
    a, b = wire_increments(t, dth, dv)
    assert a is not dth and b is not dv
    np.testing.assert_array_equal(a, ref_th)
    np.testing.assert_array_equal(b, ref_v)
    c, d = wire_increments(t, dth, dv, in_place=True)
    assert c is dth and d is dv
    np.testing.assert_array_equal(c, ref_th)
    np.testing.assert_array_equal(d, ref_v)


def test_gimbal_readings_from_the_cycle_table_are_the_encoders():
    from rins_common.timing import sample_times_ns

    t = sample_times_ns(100.0, 71_000, 150_001)
    exact = BatchEngine(load_scenario("navgrade", [], "1h"))
    assert exact._gimbal_table is not None
    np.testing.assert_array_equal(exact.gimbal_reading(t),
                                  exact.encoder.read(exact.schedule, t).rot_vehicle_imu)
    # quantizing encoders are read every time
    coarse = BatchEngine(load_scenario("navgrade", ["turntable.encoder.resolution_arcsec=20"],
                                       "1h"))
    assert coarse._gimbal_table is None
