"""`./rins run` (the ROS graph, real processes) and `./rins batch` (no middleware) give the
same numbers for the same scenario: the contract says to float rounding; the issue asks
1e-9 relative or 1 micrometre. navgrade switches every error term and the noise on, so
the seeded noise streams, the random constants, the quantization remainders and the
strapdown state must all travel the same way through both paths."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from rins_tools.bag import Bag

pytestmark = pytest.mark.ros

SCENARIO = ["--scenario", "navgrade", "--duration", "90s", "--set", "imu.rate_hz=20"]


def _cli(args, env, timeout=300):
    return subprocess.run([sys.executable, "-m", "rins_tools.cli", *args], env=env,
                          capture_output=True, text=True, timeout=timeout)


def test_run_and_batch_agree(tmp_path, ros_domain):
    run_json, batch_json = tmp_path / "run.json", tmp_path / "batch.json"
    run = _cli(["run", *SCENARIO, "--speed", "max", "--bag", str(tmp_path / "run"),
                "--json", str(run_json)], ros_domain.env)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    batch = _cli(["batch", *SCENARIO, "--out", str(tmp_path / "batch"), "--json",
                  str(batch_json)], ros_domain.env)
    assert batch.returncode == 0, batch.stderr[-2000:]
    r, b = json.loads(run_json.read_text()), json.loads(batch_json.read_text())
    assert r["samples"] == b["samples"] == {"imu": 1800, "gimbal": 1800, "fix": 90}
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
    assert series["run"].shape == series["batch"].shape == (90, 1 + len(fields))
    np.testing.assert_array_equal(series["run"][:, 0], series["batch"][:, 0])
    np.testing.assert_allclose(series["run"][:, 1:], series["batch"][:, 1:], rtol=1e-9,
                               atol=1e-6)
    # the fix covariance comes from the scenario's sensor specification in both paths
    covs = {}
    for name in ("run", "batch"):
        with Bag(tmp_path / name) as bag:
            fixes = [m for _, _, m in bag.messages(["/rins/ins/fix"])]
        assert all(f.position_covariance_type != 0 for f in fixes), name   # not UNKNOWN
        covs[name] = np.array([f.position_covariance for f in fixes])
    assert covs["run"][-1, 0] > covs["run"][0, 0] > 0     # east variance grows with ARW/VRW
    np.testing.assert_allclose(covs["run"], covs["batch"], rtol=1e-12, atol=0)
