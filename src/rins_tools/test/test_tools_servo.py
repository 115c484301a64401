"""Servo errors (turntable.servo.*) through the batch engine, against the linear model.

The joints follow the servo schedule (rins_kinematics.servo): the truth and the encoders
use it, the INS only the encoder readings and its increments. In block navigation a servo
error changes only when and where the sensor errors point, so the linear model driven by
the servo schedule's attitude history must reproduce the simulation's position error and
the difference the servo term makes. With the gimbal held there are no turns: the result
is the held one exactly.
"""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import rins_analytic as an
from rins_common.rotation import quat_to_rotvec
from rins_common.units import ARCSEC
from rins_imu_sim.config import NOISE_TERMS
from rins_kinematics.schedule import PHASE_STOP
from rins_tools.batch import BatchEngine, simulate
from rins_tools.params import initial_gimbal_parameters
from rins_tools.scenario import load_scenario

#: navgrade with every noise term off (what remains is deterministic), the INS started from
#: the true state (the linear model knows no alignment residual).
DETERMINISTIC = tuple(f"imu.{t.sensor}.{t.key}=0" for t in NOISE_TERMS) + ("ins.alignment=truth",)
TERMS = {
    "settling": ("turntable.servo.settling_arcsec=30", "turntable.servo.seed=4"),
    "ripple": ("turntable.servo.ripple_percent=5", "turntable.servo.ripple_cycles_per_turn=3",
               "turntable.servo.ripple_phase_deg=30"),
}
KEEP = ("lat_error_m", "lon_error_m", "radial_error_m", "heading_error_rad")


def _both(sets, duration="1h"):
    sc = load_scenario("navgrade", DETERMINISTIC + tuple(sets), duration)
    lin = an.run_linear_model(sc)
    sim = simulate(sc, keep=KEEP)
    k = np.searchsorted(lin.t_ns, sim.t_ns)
    assert np.array_equal(lin.t_ns[k], sim.t_ns)
    return (np.stack([lin.north_m[k], lin.east_m[k]]),
            np.stack([sim.errors.lat_error_m, sim.errors.lon_error_m]))


@pytest.fixture(scope="module")
def nominal():
    return _both(())


@pytest.mark.parametrize("term", list(TERMS))
def test_simulation_and_linear_model_agree_with_each_servo_term(term, nominal):
    """1 h of navgrade's deterministic errors on yuan16: the linear model within 1 % of the
    simulation's peak (N and E; 0.014 %), and the change the servo term makes (settling 30
    arcsec: 1.4 m; ripple 5 %: 2-7 cm) captured to 2 % of its own peak (0.4 %)."""
    lin, sim = _both(TERMS[term])
    for axis in range(2):
        peak = np.max(np.abs(sim[axis]))
        assert np.max(np.abs(lin[axis] - sim[axis])) < 0.01 * peak
        d_sim, d_lin = sim[axis] - nominal[1][axis], lin[axis] - nominal[0][axis]
        assert np.max(np.abs(d_sim)) > 1e-3                 # the term does something
        assert np.max(np.abs(d_lin - d_sim)) < 0.02 * np.max(np.abs(d_sim))


def test_with_the_gimbal_held_the_servo_terms_are_the_held_result():
    """turntable.sequence none: no turns, so no settling and no ripple, bit for bit."""
    held = ("turntable.sequence=none",)
    base = simulate(load_scenario("navgrade", held, "20min"), keep=KEEP)
    sets = held + TERMS["settling"] + TERMS["ripple"]
    got = simulate(load_scenario("navgrade", sets, "20min"), keep=KEEP)
    for key in KEEP:
        assert np.array_equal(getattr(got.errors, key), getattr(base.errors, key)), key


def test_the_encoders_read_the_servo_angles():
    """The gimbal readings of the batch engine are the servo schedule's (exact encoders),
    the stops are off the command by the drawn offsets, and the INS's reported attitude
    carries no servo error (it is read, not commanded)."""
    sc = load_scenario("ideal", TERMS["settling"] + TERMS["ripple"] + ("ins.output_rate_hz=5",),
                       "720s")
    eng = BatchEngine(sc)
    t = np.arange(1, 720 * 5) * 200_000_000
    joint = eng.joint_schedule.state(t)
    assert np.array_equal(eng.gimbal_reading(t), joint.rot_vehicle_imu)
    stop = joint.phase == PHASE_STOP
    d = joint.angles_rad[stop] - eng.schedule.state(t[stop]).angles_rad
    assert 5 * ARCSEC < np.max(np.abs(d)) < 200 * ARCSEC        # 30 arcsec 1-sigma
    chunks = list(eng.chunks())
    read = np.concatenate([c.gimbal.angles_rad for c in chunks])
    assert np.array_equal(read, eng.joint_schedule.state(
        np.concatenate([c.solution.t_ns for c in chunks])).angles_rad)
    heading = np.concatenate([c.errors.heading_error_rad for c in chunks])
    assert np.max(np.abs(heading)) < 1e-3 * ARCSEC


def test_the_ins_starts_with_the_gimbal_where_the_servo_left_it():
    """The joints start the run at the offsets the cycle's last turns leave: the batch
    engine's navigator and the graph's INS node (``initial_gimbal.*``) start from that
    gimbal attitude; nothing changes without servo terms."""
    plain = load_scenario("ideal", (), "60s")
    assert initial_gimbal_parameters(plain.values) == {}
    assert np.array_equal(BatchEngine(plain).gimbal0, [0.0, 0.0, 0.0, 1.0])
    sc = load_scenario("ideal", TERMS["settling"], "60s")
    rotvec = np.array(initial_gimbal_parameters(sc.values)["rotvec_rad"])
    eng = BatchEngine(sc)
    assert np.allclose(rotvec, quat_to_rotvec(eng.gimbal0), rtol=0, atol=1e-16)
    assert np.array_equal(eng.gimbal0, eng.joint_schedule.rot_vehicle_imu([0])[0])
    assert np.linalg.norm(rotvec) > 5 * ARCSEC


@pytest.mark.ros
def test_run_and_batch_agree_with_servo_terms(tmp_path, ros_domain):
    """The graph (turntable node: gimbal state of the servo schedule; IMU node: its truth;
    INS node: started at its gimbal attitude) gives the batch engine's numbers."""
    args = ["--scenario", "ideal", "--duration", "60s", "--set", "imu.rate_hz=20",
            "--set", "imu.gyro.bias_deg_h=[0.01,0.005,0]", "--set", "imu.accel.bias_ug=[30,-20,10]",
            *[x for item in TERMS["settling"] + TERMS["ripple"] for x in ("--set", item)]]
    out = {}
    for mode, extra in (("run", ["--speed", "max", "--no-record"]), ("batch", [])):
        path = tmp_path / f"{mode}.json"
        proc = subprocess.run([sys.executable, "-m", "rins_tools.cli", mode, *args, *extra,
                               "--json", str(path)], env=ros_domain.env, capture_output=True,
                              text=True, timeout=300)
        assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
        out[mode] = json.loads(path.read_text())
    assert out["run"]["samples"] == out["batch"]["samples"]
    for key in ("lat_error_m", "lon_error_m", "radial_error_m"):
        for stat, value in out["run"][key].items():
            assert value == pytest.approx(out["batch"][key][stat], rel=1e-9, abs=1e-6), key


@pytest.mark.parametrize("item, sequence", [
    ("turntable.servo.ripple_cycles_per_turn=0", "yuan16"),
    ("turntable.servo.settling_arcsec=-1", "yuan16"),
    ("turntable.servo.ripple_percent=80", "yuan16"),
    ("turntable.servo.settling_arcsec=5", "dual-continuous"),
])
def test_bad_servo_keys_exit_2(item, sequence):
    proc = subprocess.run(
        [sys.executable, "-m", "rins_tools.cli", "batch", "--duration", "10s",
         "--set", f"turntable.sequence={sequence}", "--set", item],
        capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert item.split("=")[0] in proc.stderr and "Traceback" not in proc.stderr
