"""Lever-arm compensation (rins_ins.lever_arm) against the exact lever-arm increments.

The exact increments are the simulator's truth (rins_kinematics.size_effect, tested
against quadrature): accelerometers at their own positions minus the rotation centre's.
The compensation sees only the measured (here: true) gyro increments and the positions.
"""
import numpy as np
import pytest

from rins_common.errors import UserError
from rins_common.site import Site
from rins_common.timing import sample_times_ns
from rins_common.units import NS
from rins_ins.config import InsConfig
from rins_ins.lever_arm import LeverArmCompensator
from rins_kinematics.schedule import yuan16
from rins_kinematics.size_effect import size_effect_truth
from rins_kinematics.truth import Truth

SITE = Site(36.0, 127.0, 0.0)
LEVER = np.array([0.002, -0.001, 0.003])
LAYOUT = np.array([[0.04, 0.012, -0.008], [-0.015, 0.035, 0.01], [0.006, -0.02, 0.03]])


def _residual(sched, rate_hz, cycles=1.0):
    """(compensated - centre, sensed - centre) per sample over ``cycles`` cycles and ten
    samples (a cycle ends with a turn's end: the next sample sees its rate step)."""
    n = int(round(sched.cycle_ns / NS * rate_hz * cycles)) + 10
    t = sample_times_ns(rate_hz, 0, n + 1)
    dth, dv = size_effect_truth(sched, SITE, LEVER, LAYOUT).increments(t)
    _, dv0 = Truth(sched, SITE).increments(t)
    return LeverArmCompensator(LEVER + LAYOUT).apply(t, dth, dv) - dv0, dv - dv0


def test_constant_rate_and_a_rate_step_by_hand():
    """About z at w: accelerometer x at (d, 0, 0) feels -w^2 d (centripetal), y at
    (d, 0, 0) the step w d of its velocity when the rate jumps from 0 to w."""
    w, d, dt = 0.2, 0.05, 0.01
    t = np.arange(6, dtype=np.int64) * int(dt * NS)
    dth = np.zeros((5, 3))
    dth[2:, 2] = w * dt                       # at rest for two samples, then turning
    pos = np.array([[d, 0, 0], [d, 0, 0], [0, 0, 0.0]])
    out = LeverArmCompensator(pos).apply(t, dth, np.zeros((5, 3)))
    np.testing.assert_allclose(out[2:, 0], w * w * d * dt, rtol=1e-14)
    np.testing.assert_allclose(out[:, 1], [0, 0, -w * d, 0, 0], rtol=1e-14, atol=1e-18)
    assert np.all(out[:, 2] == 0.0) and np.all(out[:2] == 0.0)


def test_yuan16_residual_against_the_exact_increments():
    """100 Hz, every turn boundary on a stamp: per sample the residual is 1.3e-9 m/s of a
    4.4e-3 m/s lever-arm increment (the interval-mean rates: the Earth's rate turning in
    the block); summed over the cycle 1.5e-7 m/s of 0.36 m/s (the Earth's centrifugal term
    on the offset, ``|w_ie|^2 |p| T`` = 1.9e-7 m/s over 720 s, which the truth neglects
    and the compensation removes). Asserted 1e-8 and 1e-6."""
    res, lever = _residual(yuan16(), 100.0)
    assert np.abs(lever).max() > 4e-3 and np.abs(np.cumsum(lever, axis=0)).max() > 0.3
    assert np.abs(res).max() < 1e-8
    assert np.abs(np.cumsum(res, axis=0)).max() < 1e-6


@pytest.mark.parametrize("sched,rate_hz", [(yuan16(rate_deg_s=11.0), 100.0),
                                           (yuan16(accel_deg_s2=6.0), 100.0),
                                           (yuan16(), 7.0)])
def test_residual_stays_bounded_off_the_stamps(sched, rate_hz):
    """Rate jumps inside a sample (11 deg/s, 7 Hz) are split over two samples and ramps
    (6 deg/s^2) take interval means: per sample at most one rate step |dw| |p| (3.3e-3 m/s),
    but the tangential term telescopes, so the summed residual stays within one step. What
    does not telescope is the centripetal term of a sample straddling a boundary (the mean
    rate squared is not the mean of the square): ``rate^2 tau (1 - tau/T) |p|``, at most
    ``rate^2 T |p| / 4`` per boundary (4.9e-6 m/s at 100 Hz), sign-definite in block axes.
    After two cycles measured 1.3e-4 m/s at 11 deg/s (64 boundaries inside samples: bound
    3.1e-4), 2.8e-7 with ramps and 3.0e-7 at 7 Hz (the Earth's centrifugal term of the
    other test, 1.9e-7 a cycle); asserted: that bound (plus 1e-6), against 0.7 m/s of the
    summed lever-arm increments."""
    res, _ = _residual(sched, rate_hz, cycles=2.0)
    rate = 12.0 * np.pi / 180.0
    p = np.linalg.norm(LEVER + LAYOUT, axis=1).max()
    v = np.cumsum(res, axis=0)
    assert np.abs(v).max() < 1.1 * rate * p
    bounds = sched.breakpoints(0, 2 * sched.cycle_ns)
    inside = np.count_nonzero(bounds % int(round(NS / rate_hz)) != 0)
    assert np.abs(v[-1]).max() < max(inside, 1) * rate ** 2 * p / rate_hz / 4.0 + 1e-6


def test_chunking_and_reset_change_nothing():
    sched = yuan16()
    t = sample_times_ns(100.0, 2900, 3600)
    dth, dv = size_effect_truth(sched, SITE, LEVER, LAYOUT).increments(t)
    comp = LeverArmCompensator(LEVER + LAYOUT)
    whole = comp.apply(t, dth, dv)
    comp.reset()
    parts = [comp.apply(t[a:b + 1], dth[a:b], dv[a:b]) for a, b in ((0, 99), (99, 100),
                                                                    (100, 700))]
    np.testing.assert_array_equal(np.concatenate(parts), whole)
    assert not np.array_equal(whole, dv)


def test_config_keys():
    cfg = InsConfig.from_dict({"lever_arm_compensation": True,
                               "accel_position_y_m": [0.0, 0.05, 0.0]})
    assert cfg.accel_positions_m == ((0.0, 0.0, 0.0), (0.0, 0.05, 0.0), (0.0, 0.0, 0.0))
    with pytest.raises(UserError, match=r"ins\.lever_arm_compensation.*allowed"):
        InsConfig.from_dict({"lever_arm_compensation": True})
    with pytest.raises(UserError, match=r"ins\.accel_position_x_m"):
        InsConfig.from_dict({"accel_position_x_m": [0.0, 0.05]})
