"""`./rins run` (the ROS graph, real processes) and `./rins batch` (no middleware) give the
same numbers for the same scenario: the contract says to float rounding; the issue asks
1e-9 relative or 1 micrometre. navgrade switches every error term and the noise on, so
the seeded noise streams, the random constants, the quantization remainders and the
strapdown state must all travel the same way through both paths.

``ship-transit`` (the unit under way at 15 kn in a moderate sea, wander mechanization)
and ``ideal-transit`` (the same motion without sensor errors, the height held to the
external reference the IMU node simulates) check the same on a moving vehicle: the IMU
node's truth from ``VehicleTruth``, the truth topics from ``vehicle_truth_state`` and the
INS started from the vehicle's true state (``initial.*`` parameters) against the batch
engine's. The tolerance is the moored
one: the only differences are the round trips of the truth through the messages
(latitude and longitude in degrees, the twist in base_link: about 1e-9 m) and of the
initial attitude through a rotation-vector parameter (about 1e-16 rad)."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from rins_common import earth
from rins_common.units import DEG, KNOT, NS
from rins_tools.bag import Bag

pytestmark = pytest.mark.ros

#: (scenario arguments, simulated seconds): IMU at 20 Hz, outputs at 1 Hz.
CASES = {
    # navgrade's gyrocompass alignment (600 s) is switched off: 90 s of navigation
    "navgrade": (["--scenario", "navgrade", "--duration", "90s", "--set", "imu.rate_hz=20",
                  "--set", "ins.alignment=truth"], 90),
    "ship-transit": (["--scenario", "ship-transit", "--duration", "60s", "--set",
                      "imu.rate_hz=20"], 60),
    # no sensor error; the height held to the external reference (/rins/aiding/height)
    "ideal-transit": (["--scenario", "ideal-transit", "--duration", "30s", "--set",
                       "imu.rate_hz=20"], 30),
}


def _cli(args, env, timeout=300):
    return subprocess.run([sys.executable, "-m", "rins_tools.cli", *args], env=env,
                          capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize("case", list(CASES))
def test_run_and_batch_agree(tmp_path, ros_domain, case):
    scenario, seconds = CASES[case]
    run_json, batch_json = tmp_path / "run.json", tmp_path / "batch.json"
    run = _cli(["run", *scenario, "--speed", "max", "--bag", str(tmp_path / "run"),
                "--json", str(run_json)], ros_domain.env)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    batch = _cli(["batch", *scenario, "--out", str(tmp_path / "batch"), "--json",
                  str(batch_json)], ros_domain.env)
    assert batch.returncode == 0, batch.stderr[-2000:]
    r, b = json.loads(run_json.read_text()), json.loads(batch_json.read_text())
    assert r["samples"] == b["samples"] == {"imu": 20 * seconds, "gimbal": 20 * seconds,
                                            "fix": seconds}
    assert r["lost_samples"] == 0
    for key in ("lat_error_m", "lon_error_m", "radial_error_m", "radial_error_nmi"):
        for stat, value in r[key].items():
            assert value == pytest.approx(b[key][stat], rel=1e-9, abs=1e-6), (key, stat)
    # every record, not only the summary
    fields = ("lat_error_m", "lon_error_m", "height_error_m", "radial_error_m",
              "heading_error_rad", "roll_error_rad", "pitch_error_rad")
    series = {}
    for name in ("run", "batch"):
        with Bag(tmp_path / name) as bag:
            rows = [(t, *(getattr(m, f) for f in fields))
                    for _, t, m in bag.messages(["/rins/ins/error"])]
        series[name] = np.array(rows)
    assert series["run"].shape == series["batch"].shape == (seconds, 1 + len(fields))
    np.testing.assert_array_equal(series["run"][:, 0], series["batch"][:, 0])
    np.testing.assert_allclose(series["run"][:, 1:], series["batch"][:, 1:], rtol=1e-9,
                               atol=1e-6)
    if case != "navgrade":
        _check_vehicle_truth(tmp_path, seconds)
    if case == "ideal-transit":     # error-free: no covariance; the height reference's noise
        _check_height_reference(tmp_path, seconds)
        return
    # the fix covariance comes from the scenario's sensor specification in both paths
    covs = {}
    for name in ("run", "batch"):
        with Bag(tmp_path / name) as bag:
            fixes = [m for _, _, m in bag.messages(["/rins/ins/fix"])]
        assert all(f.position_covariance_type != 0 for f in fixes), name   # not UNKNOWN
        covs[name] = np.array([f.position_covariance for f in fixes])
    assert covs["run"][-1, 0] > covs["run"][0, 0] > 0     # east variance grows with ARW/VRW
    np.testing.assert_allclose(covs["run"], covs["batch"], rtol=1e-12, atol=0)


def _check_vehicle_truth(tmp_path, seconds):
    """The run's truth rides the vehicle: its fixes are the batch bag's (to the last
    digits of the degree round trip) and cover 15 kn over ground (the ground speed stays
    within the flattening, 0.34 %, of speed_kn: docs/vehicle.md)."""
    fixes = {}
    for name in ("run", "batch"):
        with Bag(tmp_path / name) as bag:
            fixes[name] = np.array([(t, m.latitude, m.longitude, m.altitude)
                                    for _, t, m in bag.messages(["/rins/truth/fix"])])
    assert fixes["run"].shape == (seconds, 4)
    np.testing.assert_array_equal(fixes["run"][:, 0], fixes["batch"][:, 0])
    np.testing.assert_allclose(fixes["run"][:, 1:], fixes["batch"][:, 1:], rtol=0, atol=1e-12)
    lat, lon = fixes["run"][:, 1] * DEG, fixes["run"][:, 2] * DEG
    north, east, _ = earth.position_error_m(lat[-1], lon[-1], 0.0, lat[0], lon[0], 0.0)
    ground_m = 15.0 * KNOT * (fixes["run"][-1, 0] - fixes["run"][0, 0]) / NS
    assert float(np.hypot(north, east)) == pytest.approx(ground_m, rel=0.005)
    assert float(np.degrees(np.arctan2(east, north))) == pytest.approx(45.0, abs=0.5)
    # the odometry truth: the same position as the fix, in the INS odometry's convention
    with Bag(tmp_path / "run") as bag:
        odom = [m for _, _, m in bag.messages(["/rins/truth/odom"])]
    n_o, e_o, _ = earth.position_error_m(lat, lon, 0.0, 36.0 * DEG, 127.0 * DEG, 0.0)
    pos = np.array([(m.pose.pose.position.x, m.pose.pose.position.y) for m in odom])
    np.testing.assert_allclose(pos, np.stack([e_o, n_o], axis=1), rtol=0, atol=1e-6)
    # |v| is frame-free: the ground speed with the heave rate (at most 1.15 m/s in a
    # moderate sea) in quadrature, so within 0.34 % below and 1.2 % above 15 kn
    speed = np.array([np.linalg.norm([m.twist.twist.linear.x, m.twist.twist.linear.y,
                                      m.twist.twist.linear.z]) for m in odom])
    assert np.all((speed > 0.996 * 15.0 * KNOT) & (speed < 1.012 * 15.0 * KNOT)), speed
    # the run's report draws the track (truth and INS) beside the errors
    assert (tmp_path / "run" / "report" / "track.png").stat().st_size > 10_000


def _check_height_reference(tmp_path, seconds):
    """The run's INS held its height to the readings on /rins/aiding/height (one per IMU
    sample, 0.05 m noise): the height errors are those of batch (checked above) and far
    below the 0.8 m heave a height held at site.height_m would show."""
    with Bag(tmp_path / "run") as bag:
        assert bag.count("/rins/aiding/height") == 20 * seconds
        h_err = np.array([m.height_error_m for _, _, m in bag.messages(["/rins/ins/error"])])
    assert float(np.max(np.abs(h_err))) < 0.2
