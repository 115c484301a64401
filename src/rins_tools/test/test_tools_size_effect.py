"""The size effect and the INS's lever-arm compensation through the batch engine.

The simulation (exact truth per accelerometer, the INS with or without its compensation)
against the linear model (rins_analytic: the size-effect specific force as an input, the
compensation's effect as the input of the positions it does not know), short runs of
``ideal`` (no other error). bench/bench_size_effect.py prints the 24 h figures.
"""
import numpy as np
import pytest

import rins_analytic as an
from rins_kinematics.size_effect import SizeEffectTruth
from rins_kinematics.truth import Truth
from rins_tools import cli
from rins_tools.batch import BatchEngine, simulate
from rins_tools.scenario import load_scenario

AXIAL = ((0.05, 0.0, 0.0), (0.0, 0.05, 0.0), (0.0, 0.0, 0.05))
GENERAL = ((0.04, 0.012, -0.008), (-0.015, 0.035, 0.01), (0.006, -0.02, 0.03))


def _vec(v):
    return "[" + ",".join(f"{x:g}" for x in v) + "]"


def _imu(layout):
    return [f"imu.accel.position_{a}_m={_vec(p)}" for a, p in zip("xyz", layout)]


def _ins(layout, error_m=0.0):
    return ["ins.lever_arm_compensation=true"] + [
        f"ins.accel_position_{a}_m={_vec(np.asarray(p) + error_m)}" for a, p in zip("xyz", layout)]


def _compare(sets, duration="30min"):
    sc = load_scenario("ideal", sets, duration)
    sim = simulate(sc)
    lin = an.run_linear_model(sc)
    k = np.searchsorted(lin.t_ns, sim.t_ns)
    assert np.array_equal(lin.t_ns[k], sim.t_ns)
    e = sim.errors
    diff = max(np.abs(lin.east_m[k] - e.lon_error_m).max(),
               np.abs(lin.north_m[k] - e.lat_error_m).max())
    return float(np.max(e.radial_error_m)), float(lin.radial_m.max()), float(diff)


@pytest.mark.parametrize("layout", [AXIAL, GENERAL])
def test_size_effect_simulation_equals_the_linear_model(layout):
    """30 min of yuan16, the size effect alone: 5.18 m (axial: the sign-definite
    centripetal term) and 8.07 m (general) radial peak; the linear model within 2.3e-5 /
    1.6e-4 m (4.5e-6 / 2.0e-5 of the peak; 24 h: 1.7e-4 of the peak, in
    bench_size_effect); asserted 1e-3 of the peak."""
    peak, lin_peak, diff = _compare(_imu(layout))
    assert peak > 1.0
    assert diff < 1e-3 * peak, (peak, lin_peak, diff)


def test_size_effect_on_the_moving_path():
    """A calm moored ship heading east (the static stand on the moving-vehicle path:
    VehicleTruth per accelerometer, the moving-base linear model): 8.07 m peak, the
    linear model within 1.2e-2 m (0.15 %: the moving path places the rate steps' impulses
    at the grid step's middle, no first moments); compensated, the floor (6.1e-6 m).
    Asserted 1 % and 2e-5 m."""
    calm = ["vehicle.motion=moored", "vehicle.sea_state=none", "vehicle.heading_deg=90"]
    peak, _, diff = _compare(calm + _imu(GENERAL))
    assert peak > 1.0 and diff < 1e-2 * peak, (peak, diff)
    peak, lin_peak, _ = _compare(calm + _imu(GENERAL) + _ins(GENERAL))
    assert peak < 2e-5 and lin_peak < 2e-5, (peak, lin_peak)


def test_compensation_brings_the_error_to_the_floor():
    """With the exact positions the INS removes the size effect: 30 min radial peak
    6.19e-6 m, the emulator's own floor (6.16e-6 m without any error), against 8.07 m
    uncompensated; the linear model's input is then the Earth's centrifugal term on the
    offset only (3.1e-6 m). Asserted: below 2e-5 m in both."""
    floor, _, _ = _compare([])
    peak, lin_peak, diff = _compare(_imu(GENERAL) + _ins(GENERAL))
    assert floor < 1e-5
    assert peak < 2e-5 and lin_peak < 2e-5 and diff < 2e-5, (peak, lin_peak, diff)


def test_a_calibration_error_is_the_linear_models_input():
    """The INS knows every position 5 mm off on each axis: what is left is the lever-arm
    term of the 5 mm (the terms are linear in the position); the linear model takes that
    exactly: peak 15.7 mm, difference 1.5e-5 m (0.095 %; the INS's floor). Asserted:
    within 1 % of the peak."""
    peak, _, diff = _compare(_imu(GENERAL) + _ins(GENERAL, 5e-3))
    assert peak > 5e-3
    assert diff < 1e-2 * peak, (peak, diff)


def test_gimbal_held_has_no_size_effect():
    """No turns: the block's only rotation is the Earth's, whose centrifugal term on the
    offset the truth neglects (5e-10 m/s^2 per 0.1 m): the run is the ideal one, exactly."""
    held = ["turntable.sequence=none"]
    a = simulate(load_scenario("ideal", held, "20min"))
    b = simulate(load_scenario("ideal", held + _imu(GENERAL), "20min"))
    np.testing.assert_array_equal(a.errors.radial_error_m, b.errors.radial_error_m)


def test_equal_positions_are_the_lever_arm_and_zero_is_the_plain_truth():
    r = (0.01, -0.02, 0.03)
    a = simulate(load_scenario("ideal", _imu((r, r, r)), "20min"))
    b = simulate(load_scenario("ideal", [f"imu.lever_arm_m={_vec(r)}"], "20min"))
    for key in a.errors.fields:
        np.testing.assert_array_equal(getattr(a.errors, key), getattr(b.errors, key))
    assert type(BatchEngine(load_scenario("navgrade", [], "10min")).truth) is Truth
    engine = BatchEngine(load_scenario("navgrade", _imu(GENERAL), "10min"))
    assert isinstance(engine.truth, SizeEffectTruth) and len(engine.truth.truths) == 3


@pytest.mark.parametrize("item,key", [
    ("imu.accel.position_x_m=[0.05,0]", "imu.accel.position_x_m"),
    ("imu.accel.position_y_m=[0,2,0]", "imu.accel.position_y_m"),
    ("ins.lever_arm_compensation=maybe", "ins.lever_arm_compensation"),
    ("ins.lever_arm_compensation=true", "ins.lever_arm_compensation"),
    ("ins.accel_position_z_m=[0,0,nan]", "ins.accel_position_z_m"),
])
def test_bad_input_exits_2(item, key, capsys):
    assert cli.main(["batch", "--duration", "10s", "--set", item]) == 2
    err = capsys.readouterr().err
    assert key in err and "allowed" in err or "expected" in err, err
    assert "Traceback" not in err
