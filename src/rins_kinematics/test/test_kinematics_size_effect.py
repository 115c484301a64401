"""The size effect (rins_kinematics.size_effect): each accelerometer at its own position.

Independent check: accelerometer i's increment against ``scipy.integrate.quad`` of the
pointwise lever-arm specific force of its own point (the shared quadrature reference of
test_kinematics_vehicle, ``_lever_dv_reference``: alpha by differences, the rate steps at
the piece boundaries), component i only. Structural checks: three equal positions are the
single-lever-arm truth bit for bit; zero positions give the plain truth itself; chunking and
the cycle table change no bit.
"""
import importlib.util
from pathlib import Path

import numpy as np
import pytest

from rins_common.site import Site
from rins_common.timing import sample_times_ns
from rins_kinematics.schedule import yuan16
from rins_kinematics.size_effect import SizeEffectTruth, accel_positions, size_effect_truth
from rins_kinematics.truth import Truth, VehicleTruth
from rins_kinematics.vehicle import Vehicle, VehicleConfig

_spec = importlib.util.spec_from_file_location(
    "_vehicle_quad", Path(__file__).with_name("test_kinematics_vehicle.py"))
_vq = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_vq)

SITE = Site(36.0, 127.0, 0.0)
LEVER = np.array([0.002, -0.001, 0.003])
#: A navigation-grade block's layout: a few cm, every component (block axes, m).
LAYOUT = np.array([[0.04, 0.012, -0.008], [-0.015, 0.035, 0.01], [0.006, -0.02, 0.03]])


def test_positions_are_the_lever_arm_plus_each_offset():
    np.testing.assert_array_equal(accel_positions(LEVER, LAYOUT), LEVER + LAYOUT)


@pytest.mark.parametrize("name", ["moored", "transit"])
@pytest.mark.parametrize("rate_hz,k0,sched", [
    (100.0, 2999, yuan16()), (1.0, 44, yuan16()), (100.0, 4635, yuan16(rate_deg_s=11.0)),
    (10.0, 299, yuan16(accel_deg_s2=6.0)), (100.0, 1495, yuan16())])
def test_each_accelerometer_matches_quadrature_of_its_point(name, rate_hz, k0, sched):
    """Component i against quad of ``f_b + alpha x p_i + w x (w x p_i)`` plus the rate
    steps at ``p_i`` (turn start on a stamp, turn end on the 1 Hz stamp, a jump inside a
    sample at 11 deg/s, a ramp, a stop): the issue's 1e-10 m/s (the reference's own error
    is below 1e-13 m/s, test_kinematics_vehicle)."""
    v = _vq._vehicle(name)
    t = sample_times_ns(rate_hz, k0, k0 + 3)
    tr = size_effect_truth(sched, SITE, LEVER, LAYOUT, vehicle=v)
    assert isinstance(tr, SizeEffectTruth) and len(tr.truths) == 3
    dth, dv = tr.increments(t)
    dth0, _ = VehicleTruth(sched, v).increments(t)
    np.testing.assert_array_equal(dth, dth0)          # the gyros do not see the positions
    for k in range(2):
        for i in range(3):
            ref = _vq._lever_dv_reference(v, sched, t[k] / 1e9, t[k + 1] / 1e9,
                                          LEVER + LAYOUT[i])
            assert abs(dv[k, i] - ref[i]) < 1e-10, (k, i, dv[k, i] - ref[i])


@pytest.mark.parametrize("rate_hz,k0", [(100.0, 2999), (100.0, 4499), (7.0, 300)])
def test_static_truth_matches_quadrature_of_its_point(rate_hz, k0):
    """The static test stand (Truth per point): quad on a calm moored ship heading east
    (the same motion); the static truth neglects the Earth's centrifugal term on the
    offset, ``|w_ie|^2 |p| T`` = 2.6e-10 m/s per second for 5 cm: 1e-10 m/s at 7 Hz."""
    calm = Vehicle(VehicleConfig.from_dict({"motion": "moored", "sea_state": "none",
                                            "heading_deg": 90.0}), SITE)
    sched = yuan16()
    t = sample_times_ns(rate_hz, k0, k0 + 3)
    _, dv = size_effect_truth(sched, SITE, LEVER, LAYOUT).increments(t)
    for k in range(2):
        for i in range(3):
            ref = _vq._lever_dv_reference(calm, sched, t[k] / 1e9, t[k + 1] / 1e9,
                                          LEVER + LAYOUT[i])
            assert abs(dv[k, i] - ref[i]) < 1e-10, (k, i, dv[k, i] - ref[i])


@pytest.mark.parametrize("moving", [False, True])
def test_equal_positions_are_the_single_lever_arm_bit_for_bit(moving):
    sched = yuan16()
    v = _vq._vehicle("transit") if moving else None
    r = np.array([0.01, 0.02, -0.03])
    tr = size_effect_truth(sched, SITE, LEVER, [r, r, r], vehicle=v)
    assert len(tr.truths) == 1
    one = VehicleTruth(sched, v, LEVER + r) if moving else Truth(sched, SITE, LEVER + r)
    t = sample_times_ns(100.0, 0, 3001 if moving else 73_001)
    for a, b in zip(tr.increments(t), one.increments(t)):
        np.testing.assert_array_equal(a, b)


def test_zero_positions_are_the_plain_truth():
    sched = yuan16()
    assert type(size_effect_truth(sched, SITE, LEVER, np.zeros((3, 3)))) is Truth
    assert type(size_effect_truth(sched, SITE, LEVER, None)) is Truth
    v = _vq._vehicle("moored")
    assert type(size_effect_truth(sched, SITE, LEVER, None, vehicle=v)) is VehicleTruth


def test_component_i_is_truth_i_and_the_cycle_table_changes_nothing():
    """Each column is the column of the single-lever-arm truth at that accelerometer's
    point, bit for bit, with and without the per-truth cycle tables, in any chunking."""
    sched = yuan16()
    t = sample_times_ns(100.0, 0, 2 * 72_000 + 5001)
    tr = size_effect_truth(sched, SITE, LEVER, LAYOUT)
    dth, dv = tr.increments(t)
    for i in range(3):
        _, dvi = Truth(sched, SITE, LEVER + LAYOUT[i]).increments(t)
        np.testing.assert_array_equal(dv[:, i], dvi[:, i])
    assert tr.cache_cycle(100.0)
    parts = [tr.increments(t[a:b + 1]) for a, b in ((0, 80_000), (80_000, 100_001),
                                                  (100_001, len(t) - 1))]
    np.testing.assert_array_equal(np.concatenate([p[1] for p in parts]), dv)
    np.testing.assert_array_equal(np.concatenate([p[0] for p in parts]), dth)


def test_rate_steps_are_each_accelerometers_own():
    sched = yuan16()
    t = sample_times_ns(100.0, 0, 72_001)
    tr = size_effect_truth(sched, SITE, LEVER, LAYOUT)
    steps = np.zeros((72_000, 3))
    tr._add_rate_steps(t, steps)
    assert np.abs(steps).max() > 1e-4                     # ~ 12 deg/s x 4 cm
    for i in range(3):
        ref = np.zeros((72_000, 3))
        Truth(sched, SITE, LEVER + LAYOUT[i])._add_rate_steps(t, ref)
        np.testing.assert_array_equal(steps[:, i], ref[:, i])
