"""The error-free floor against the IMU rate: the turn boundaries (S4a / W5) and the
third-order in-turn residual that is left (docs/navigation.md, "Floor against the IMU
rate"; bench/bench_ins_rate_floor.py prints the 2 h table)."""
import numpy as np
import pytest

from rins_common import earth
from rins_common.site import Site
from rins_common.timing import sample_times_ns
from rins_ins.config import InsConfig
from rins_ins.navigator import Navigator
from rins_ins.strapdown import Strapdown, initial_state
from rins_kinematics.schedule import yuan16
from rins_kinematics.truth import Truth

SITE = Site(36.0, 127.0, 0.0)
SECONDS = 600.0     # 10 min: six 180 deg turns at 12 deg/s


def _truth(rate_hz):
    t = sample_times_ns(rate_hz, 0, int(SECONDS * rate_hz) + 1)
    return t, *Truth(yuan16(), SITE).increments(t)


def _peak_radial_m(lat, lon):
    e_n, e_e, _ = earth.position_error_m(lat, lon, 0.0, SITE.lat_rad, SITE.lon_rad, 0.0)
    return float(np.max(np.hypot(e_n, e_e)))


def _navigator_peak(rate_hz, mechanization):
    """The INS as the batch engine runs it: the gimbal from the encoders (here exact)."""
    t, dth, dv = _truth(rate_hz)
    nav = Navigator(SITE, InsConfig(mechanization=mechanization))
    sol = nav.update(t, dth, dv, yuan16().rot_vehicle_imu)
    return _peak_radial_m(sol.lat_rad, sol.lon_rad)


@pytest.mark.parametrize("mechanization", ["geodetic", "wander"])
def test_low_rate_floor_is_bounded_and_third_order(mechanization):
    """10 min of ``ideal``: measured 5.3 m at 1 Hz and 5.4 mm at 10 Hz (both kernels).
    With the gimbal's rate steps taken out of the two-sample terms at the turn
    boundaries (exact to second order), what is left is the two-sample terms' third-order
    in-turn residual: the Earth rate and gravity turn in the block at the gimbal rate W_g,
    a motion they follow to ``(W_g T)^3`` (T the IMU period; docs/navigation.md), so the
    floor falls as T^3: 1000 from 1 Hz to 10 Hz (measured 977). Bounds: about twice the
    measured floors, and the ratio within 30 % of 1000 (the position error is the Schuler
    response to the same residual at both rates)."""
    p1 = _navigator_peak(1.0, mechanization)
    p10 = _navigator_peak(10.0, mechanization)
    assert p1 < 10.0 and p10 < 0.01
    assert 700.0 < p1 / p10 < 1300.0


def test_turn_boundaries_in_the_geodetic_kernel():
    """Without the gimbal's rotations (the plain two-sample terms) the rate steps at the
    turn boundaries add a first-order coning and sculling term, ``r x (W T)`` and
    ``r x dv`` over 12 per boundary: at 10 Hz the 10 min floor is 0.031 m, 5.7 times the
    one with them (S4a); asserted above 4 times."""
    t, dth, dv = _truth(10.0)
    cfg = InsConfig()
    plain = Strapdown(initial_state(SITE, cfg), cfg)
    o = plain.update(t, dth, dv)
    p_plain = _peak_radial_m(o.lat_rad, o.lon_rad)
    assert p_plain > 4.0 * _navigator_peak(10.0, "geodetic")
