"""The report's track plot of vehicle scenarios: the plane coordinates (lat/lon chart with
true-length aspect, unwrapped across the antimeridian, an azimuthal view about the pole),
and ``track.png`` written from a batch bag of ``ship-transit`` whose truth fixes ride the
vehicle (not from a moored one)."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from rins_common import earth
from rins_common import topics as T
from rins_common.units import DEG, KNOT, NS
from rins_tools import plots
from rins_tools.bag import Bag
from rins_tools.report import write_report


def test_track_coordinates_chart_antimeridian_and_pole():
    tr = plots.Track("a", np.array([10.0, 10.5]), np.array([179.9, -179.8]))
    ((x, y),), (xl, yl), aspect = plots.track_coordinates([tr])
    np.testing.assert_allclose(x, [179.9, 180.2], atol=1e-9)     # no jump of 360 deg
    np.testing.assert_array_equal(y, [10.0, 10.5])
    assert aspect == pytest.approx(1.0 / np.cos(10.25 * DEG), rel=1e-12)
    assert (xl, yl) == ("longitude [deg]", "latitude [deg]")
    polar = plots.Track("p", np.array([89.0, 89.0, 88.0]), np.array([90.0, 0.0, 180.0]))
    ((x, y),), (xl, _), aspect = plots.track_coordinates([polar])
    # radius 90 - lat, lon 0 straight down, lon 90 to the right
    np.testing.assert_allclose(x, [1.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(y, [0.0, -1.0, 2.0], atol=1e-12)
    assert aspect == 1.0 and "north pole" in xl


def _batch(scenario, out):
    p = subprocess.run([sys.executable, "-m", "rins_tools.cli", "batch", "--scenario", scenario,
                        "--duration", "120s", "--set", "imu.rate_hz=20", "--set",
                        "ins.alignment=truth", "--out", str(out)],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]


def test_report_draws_the_track_of_a_vehicle_scenario(tmp_path):
    _batch("ship-transit", tmp_path / "ship")
    assert (tmp_path / "ship" / "track.png").stat().st_size > 10_000
    with Bag(tmp_path / "ship") as bag:
        fix = np.array([(t, m.latitude, m.longitude) for _, t, m in bag.messages([T.TRUTH_FIX])])
    # the batch bag's truth is the vehicle's: 15 kn over ground, course 045
    north, east, _ = earth.position_error_m(fix[-1, 1] * DEG, fix[-1, 2] * DEG, 0.0,
                                            fix[0, 1] * DEG, fix[0, 2] * DEG, 0.0)
    assert np.hypot(north, east) == pytest.approx(
        15.0 * KNOT * (fix[-1, 0] - fix[0, 0]) / NS, rel=0.005)
    assert np.degrees(np.arctan2(east, north)) == pytest.approx(45.0, abs=0.5)
    files = write_report(tmp_path / "ship", tmp_path / "again")
    assert tmp_path / "again" / "track.png" in files
    _batch("navgrade", tmp_path / "moored")
    assert not (tmp_path / "moored" / "track.png").exists()
    assert (tmp_path / "moored" / "radial_error.png").exists()
