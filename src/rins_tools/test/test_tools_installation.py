"""Gimbal and installation geometry errors through the batch engine (issue 14).

The truth moves the block with the real geometry (``rins_kinematics.installation``), the
encoders read the joint angles and the INS assumes the nominal ``Rx(o) Rz(i)``. It
navigates the block from the block's own increments, starting from its true attitude, so
the position stays at the ideal floor; the reported vehicle attitude is off by the linear
term ``phi_v`` of eq. (2) (``installation.attitude_error_vehicle``), with the
sequence turning (yuan16) and with the gimbal held (``none``). The linear model's own
vehicle attitude (``rins_analytic.runner.attitude_error_vehicle``: block error plus this
term) is checked with a gyro bias on top.
"""
from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from rins_analytic.runner import attitude_error_vehicle as linear_attitude
from rins_analytic.runner import run_linear_model
from rins_common.rotation import dcm_to_rpy, quat_from_rotvec, quat_mul, quat_to_dcm, quat_to_rotvec
from rins_kinematics.installation import attitude_error_vehicle, rot_vehicle_imu_zero
from rins_kinematics.vehicle import Vehicle
from rins_tools import cli
from rins_tools.batch import BatchEngine, simulate
from rins_tools.params import initial_parameters
from rins_tools.scenario import load_scenario

KEEP = ("lat_error_m", "lon_error_m", "roll_error_rad", "pitch_error_rad", "heading_error_rad")
TERMS = {
    "nonorthogonality": ["turntable.geometry.nonorthogonality_arcsec=30"],
    "base": ["turntable.geometry.base_misalignment_arcsec=[10,-20,15]"],
    "mounting": ["imu.mounting_misalignment_arcsec=[25,-12,40]"],
}
ALL = [s for v in TERMS.values() for s in v]
DURATION = "1800s"


def _attitude(errors):
    return np.stack([errors.roll_error_rad, errors.pitch_error_rad,
                     errors.heading_error_rad], axis=-1)


@pytest.mark.parametrize("sequence,frame", [("yuan16", "block"), ("none", "block"),
                                            ("yuan16", "vehicle")])
@pytest.mark.parametrize("term", list(TERMS))
def test_each_term_moves_the_attitude_output_only(term, sequence, frame):
    """Each term alone, 30 min: position within 1 mm of the ideal run (the turn-boundary
    term of the coning correction takes the gimbal's rotation over a sample from the
    nominal geometry: (1e-4) x (a sub-mm term)); vehicle attitude error vs the linear term
    within 1 % of its peak (the neglected second order is below |angle|^2 ~ 1e-8 rad,
    0.01 % of a 1e-4 rad peak). ``ins.nav_frame: vehicle`` too: its vehicle frame is the
    block composed with the nominal gimbal of the same readings."""
    opts = ["ins.output_rate_hz=1", f"turntable.sequence={sequence}", f"ins.nav_frame={frame}"]
    base = simulate(load_scenario("ideal", opts, DURATION), keep=KEEP)
    sc = load_scenario("ideal", TERMS[term] + opts, DURATION)
    got = simulate(sc, keep=KEEP)
    if term == "nonorthogonality" and sequence == "none":
        # the inner joint stays at 0, where the tilted inner axis does not matter
        for key in KEEP:
            np.testing.assert_array_equal(getattr(got.errors, key), getattr(base.errors, key))
        return
    for key in ("lat_error_m", "lon_error_m"):
        assert np.max(np.abs(getattr(got.errors, key) - getattr(base.errors, key))) < 1e-3
    inst = sc.turntable.installation(sc.imu.mounting_misalignment_arcsec)
    predicted = attitude_error_vehicle(sc.turntable.joint_schedule().state(got.t_ns).angles_rad,
                                       inst)
    sim = _attitude(got.errors) - _attitude(base.errors)
    peak = np.max(np.abs(predicted))
    assert peak > 40e-6                                   # tens of arcsec: not vacuous
    assert_allclose(sim, predicted, rtol=0, atol=0.01 * peak)


def test_linear_model_attitude_with_a_bias_and_every_term():
    """paper-fig2 (gyro x bias) with all three terms, 30 min: the linear model's vehicle
    attitude (block error rotated into the vehicle plus the geometry term) against the
    simulation within 1 % of each axis' peak, and its latitude error within 1 % of the
    simulation's peak (the geometry changes the latter by under 1 mm)."""
    sc = load_scenario("paper-fig2", ALL + ["ins.output_rate_hz=1"], DURATION)
    got = simulate(sc, keep=KEEP)
    lm = run_linear_model(sc)
    att = linear_attitude(sc, lm)
    rows = np.searchsorted(got.t_ns, lm.t_ns[1:])
    assert np.array_equal(got.t_ns[rows], lm.t_ns[1:])
    sim = _attitude(got.errors)[rows]
    peak = np.max(np.abs(att[1:]), axis=0)
    assert np.all(peak > 40e-6)
    assert_allclose(sim, att[1:], rtol=0, atol=0.01 * peak.min())
    lat = got.errors.lat_error_m[rows]
    assert np.max(np.abs(lat - lm.north_m[1:])) < 0.01 * np.max(np.abs(lat))


def test_default_geometry_leaves_everything_as_it_was():
    """All angles 0 (the default): the truth's schedule is the joints' own object and the
    INS starts as before (no initial state of its own)."""
    sc = load_scenario("ideal", [], "60s")
    eng = BatchEngine(sc)
    assert eng.block_schedule is eng.joint_schedule
    assert eng._true_start(None) is None
    assert initial_parameters(sc.values) == {}


def test_graph_ins_starts_from_the_blocks_true_attitude():
    """The INS node's initial.* (./rins run) carry the same start as the batch engine's."""
    sc = load_scenario("ideal", ALL, "60s")
    init = initial_parameters(sc.values)
    inst = sc.turntable.installation(sc.imu.mounting_misalignment_arcsec)
    q = quat_mul(sc.site.rot_n_vehicle, rot_vehicle_imu_zero(inst))
    assert_allclose(init["attitude_rotvec_rad"], quat_to_rotvec(q), rtol=0, atol=1e-15)
    assert_allclose([init["latitude_rad"], init["longitude_rad"], init["height_m"]],
                    [sc.site.lat_rad, sc.site.lon_rad, sc.site.height_m], rtol=0, atol=0)
    start = BatchEngine(sc)._true_start(None)
    assert_allclose(quat_to_rotvec(start.rot_n_b), init["attitude_rotvec_rad"], atol=1e-15)


@pytest.mark.parametrize("setting,match", [
    ("turntable.geometry.nonorthogonality_arcsec=5000", "nonorthogonality_arcsec: 5000"),
    ("turntable.geometry.base_misalignment_arcsec=[0,4000,0]", "base_misalignment_arcsec"),
    ("imu.mounting_misalignment_arcsec=[1,2]", "mounting_misalignment_arcsec"),
])
def test_bad_values_exit_2(setting, match, capsys):
    assert cli.main(["batch", "--scenario", "ideal", "--duration", "10s",
                     "--set", setting]) == 2
    err = capsys.readouterr().err
    assert match in err and "Traceback" not in err


def test_two_axis_sequence_with_geometry_exits_2(capsys):
    assert cli.main(["batch", "--scenario", "ideal", "--duration", "10s", "--set",
                     "turntable.sequence=dual-continuous", "--set",
                     "imu.mounting_misalignment_arcsec=[0,0,5]"]) == 2
    err = capsys.readouterr().err
    assert "dual-continuous" in err and "not modelled" in err


def test_moving_vehicle_too():
    """A ship in transit (VehicleTruth of the block schedule), all terms, 10 min: position
    within 1 mm of the run without them; attitude error vs the linear term, turned into
    roll/pitch/heading differences of ``rot_n_vehicle exp(phi_v)`` (not level at sea),
    within 1 % of the peak."""
    opts = ["ins.output_rate_hz=1", "vehicle.motion=transit", "vehicle.sea_state=moderate"]
    base = simulate(load_scenario("ideal", opts, "600s"), keep=KEEP)
    sc = load_scenario("ideal", ALL + opts, "600s")
    got = simulate(sc, keep=KEEP)
    for key in ("lat_error_m", "lon_error_m"):
        assert np.max(np.abs(getattr(got.errors, key) - getattr(base.errors, key))) < 1e-3
    inst = sc.turntable.installation(sc.imu.mounting_misalignment_arcsec)
    phi = attitude_error_vehicle(sc.turntable.joint_schedule().state(got.t_ns).angles_rad, inst)
    q = Vehicle(sc.vehicle, sc.site).state(got.t_ns).rot_n_vehicle
    rpy = dcm_to_rpy(quat_to_dcm(q))
    predicted = dcm_to_rpy(quat_to_dcm(quat_mul(q, quat_from_rotvec(phi)))) - rpy
    predicted = (predicted + np.pi) % (2 * np.pi) - np.pi
    peak = np.max(np.abs(predicted))
    assert peak > 40e-6
    assert_allclose(_attitude(got.errors) - _attitude(base.errors), predicted, rtol=0,
                    atol=0.01 * peak)
