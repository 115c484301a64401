"""Self-alignment through the ROS graph: `./rins run` (the INS node aligning itself on
its live streams) and `./rins batch` give the same numbers, and both report navigation
errors only after the alignment (docs/navigation.md, "Self-alignment": the alignment
occupies [0, ins.alignment_s] of the run)."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

pytestmark = pytest.mark.ros

#: navgrade (every error term and noise), 20 Hz, a 30 s alignment then 30 s of navigation.
ARGS = ["--scenario", "navgrade", "--duration", "60s", "--set", "imu.rate_hz=20", "--set",
        "ins.alignment=gyrocompass", "--set", "ins.alignment_s=30"]


def _cli(args, env, timeout=300):
    return subprocess.run([sys.executable, "-m", "rins_tools.cli", *args], env=env,
                          capture_output=True, text=True, timeout=timeout)


def test_run_and_batch_agree_with_self_alignment(tmp_path, ros_domain):
    run_json, batch_json = tmp_path / "run.json", tmp_path / "batch.json"
    run = _cli(["run", *ARGS, "--speed", "max", "--bag", str(tmp_path / "run"), "--json",
                str(run_json)], ros_domain.env)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    batch = _cli(["batch", *ARGS, "--json", str(batch_json)], ros_domain.env)
    assert batch.returncode == 0, batch.stderr[-2000:]
    r, b = json.loads(run_json.read_text()), json.loads(batch_json.read_text())
    # every sample consumed; fixes only after the alignment (stamps 31 .. 60 s)
    assert r["samples"] == b["samples"] == {"imu": 1200, "gimbal": 1200, "fix": 30}
    for key in ("lat_error_m", "lon_error_m", "radial_error_m"):
        for stat, value in r[key].items():
            assert value == pytest.approx(b[key][stat], rel=1e-9, abs=1e-6), (key, stat)
    al = b["alignment"]
    assert al["duration_s"] == pytest.approx(30.0)
    # the INS node publishes its alignment (/rins/ins/alignment); the run's summary has it,
    # equal to the batch engine's (the same filter on the same samples, the same truth)
    assert set(r["alignment"]) == set(al)
    for key, value in al.items():
        assert r["alignment"][key] == pytest.approx(value, rel=1e-9, abs=1e-9), key
    # and so has the summary of the recorded bag (./rins report)
    rep = _cli(["report", str(tmp_path / "run"), "--json", str(tmp_path / "rep.json")],
               ros_domain.env)
    assert rep.returncode == 0, rep.stderr[-2000:]
    rj = json.loads((tmp_path / "rep.json").read_text())
    assert rj["alignment"] == pytest.approx(r["alignment"], rel=1e-12)
    # 30 s cannot gyrocompass (the filter knows: its 1-sigma is degrees); consistent with it
    assert abs(al["heading_error_arcmin"]) < 4.0 * al["heading_sigma_arcmin"]
