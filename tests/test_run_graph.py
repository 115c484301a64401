"""``./rins run`` end to end: the real node processes, a real bag, the summary, the report.

One recorded run of a few simulated minutes with a 20 Hz IMU (module fixture) is checked
from every side: exact message counts and stamps, the stored scenario, the contract's
summary JSON, the plots and logs beside the bag, ``./rins report`` of it. A second run is
interrupted with SIGINT (Ctrl-C) in the middle and must still leave a readable bag.
"""
from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml

pytest.importorskip("rclpy")
pytest.importorskip("rins_msgs.msg")  # built by ./rins (colcon)

from rins_common import topics as T
from rins_common.timing import sample_times_ns
from rins_common.units import NS
from rins_tools.bag import Bag
from rins_tools.summary import CONTRACT_KEYS

pytestmark = pytest.mark.ros

CLI = [sys.executable, "-m", "rins_tools.cli"]
RATE_HZ = 20.0
DURATION_S = 150.0
N_IMU = int(DURATION_S * RATE_HZ)
N_OUT = int(DURATION_S * 1.0)  # ins.output_rate_hz default 1 Hz: truth and INS outputs
#: Liveness bound for a run of this size (start-up of four processes on a loaded 2-core
#: machine dominates); not a benchmark.
RUN_TIMEOUT_S = 280


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env.pop("ROS_DOMAIN_ID", None)  # a private domain of its own
    return env


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("run")
    bag, js = tmp / "bag", tmp / "summary.json"
    proc = subprocess.run(
        [*CLI, "run", "--duration", f"{DURATION_S:g}s", "--set", f"imu.rate_hz={RATE_HZ:g}",
         "--bag", str(bag), "--json", str(js)],
        env=_env(), capture_output=True, text=True, timeout=RUN_TIMEOUT_S)
    return proc, bag, js


def test_run_exits_0_on_a_private_domain(run):
    proc, _bag, _js = run
    assert proc.returncode == 0, proc.stderr
    assert re.search(r"ROS domain \d+ \(private", proc.stderr), proc.stderr
    assert "Traceback" not in proc.stderr


def test_bag_reads_back_with_exact_counts(run):
    _proc, bag_dir, _js = run
    with Bag(bag_dir) as bag:
        # IMU and gimbal at every IMU stamp, exactly duration x rate
        assert bag.count(T.IMU_RAW) == N_IMU
        assert bag.count(T.GIMBAL_STATE) == N_IMU
        assert bag.count(T.GIMBAL_JOINTS) == N_IMU
        for topic in (T.TRUTH_FIX, T.TRUTH_ODOM, T.INS_FIX, T.INS_ODOM, T.INS_IMU, T.INS_ERROR):
            assert bag.count(topic) == N_OUT, topic
        assert bag.count(T.SCENARIO) == 1 and bag.count(T.IMU_ERROR_MODEL) == 1
        imu = np.array([t for _tp, t, _d in bag.messages([T.IMU_RAW], raw=True)])
        gimbal = np.array([t for _tp, t, _d in bag.messages([T.GIMBAL_STATE], raw=True)])
        np.testing.assert_array_equal(imu, sample_times_ns(RATE_HZ, 1, N_IMU + 1))
        np.testing.assert_array_equal(gimbal, imu)  # they pair by exact stamp
        assert bag.last_stamp(T.CLOCK) == int(DURATION_S * NS)
        stored = yaml.safe_load(bag.scenario_yaml())
        assert stored["name"] == "quickstart" and stored["imu"]["rate_hz"] == RATE_HZ
        assert stored["duration_s"] == DURATION_S
        errors = [m for _tp, _t, m in bag.messages([T.INS_ERROR])]
    # a clean stream: every IMU sample paired with its gimbal state, nothing flagged
    assert all(m.status == 0 for m in errors)
    last = errors[-1]
    assert (last.imu_samples, last.gaps, last.duplicates, last.gimbal_missing) == (N_IMU, 0, 0, 0)


def test_summary_json_has_every_contract_key(run):
    _proc, bag_dir, js = run
    s = json.loads(js.read_text())
    assert set(CONTRACT_KEYS) <= set(s)
    assert s["mode"] == "run" and s["scenario"] == "quickstart"
    assert s["duration_s"] == DURATION_S and s["imu_rate_hz"] == RATE_HZ
    assert s["samples"] == {"imu": N_IMU, "gimbal": N_IMU, "fix": N_OUT}
    assert s["lost_samples"] == 0 and s["complete"] is True
    for k in ("lat_error_m", "lon_error_m"):
        assert set(s[k]) == {"final", "peak_abs"} and s[k]["peak_abs"] >= abs(s[k]["final"])
    for k in ("radial_error_m", "radial_error_nmi"):
        assert set(s[k]) == {"final", "peak"} and s[k]["peak"] >= s[k]["final"] >= 0
    assert s["radial_error_nmi"]["peak"] * 1852.0 == pytest.approx(s["radial_error_m"]["peak"],
                                                                  rel=1e-12)
    assert s["wall_s"] > 0 and s["speed_x"] == pytest.approx(DURATION_S / s["wall_s"])
    # the same summary is kept beside the bag
    assert json.loads((bag_dir / "summary.json").read_text()) == s


def test_plots_and_logs_beside_the_bag(run):
    _proc, bag_dir, _js = run
    pngs = sorted(p.name for p in (bag_dir / "report").glob("*.png"))
    assert pngs == ["gimbal.png", "imu_rates.png", "position_error.png", "radial_error.png"]
    assert all((bag_dir / "report" / p).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in pngs)
    for role in ("turntable", "imu", "ins", "recorder"):
        assert (bag_dir / "logs" / f"{role}.log").stat().st_size > 0, role
        assert (bag_dir / "logs" / f"{role}.params.yaml").exists() or role == "recorder"


def test_report_of_the_run_bag_gives_the_same_numbers(run, tmp_path):
    _proc, bag_dir, js = run
    out, rjs = tmp_path / "plots", tmp_path / "report.json"
    proc = subprocess.run([*CLI, "report", str(bag_dir), "--out", str(out), "--json", str(rjs)],
                          env=_env(), capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    r, s = json.loads(rjs.read_text()), json.loads(js.read_text())
    assert r["mode"] == "report" and set(CONTRACT_KEYS) <= set(r)
    for k in ("lat_error_m", "lon_error_m", "radial_error_m", "radial_error_nmi", "samples",
              "lost_samples", "duration_s", "imu_rate_hz", "scenario"):
        assert r[k] == s[k], k
    assert len(list(out.glob("*.png"))) == 4


# ------------------------------------------------------------------ Ctrl-C mid-run
def test_ctrl_c_mid_run_leaves_a_readable_bag(tmp_path):
    bag_dir = tmp_path / "bag"
    err = tmp_path / "stderr"
    with open(err, "w") as ferr:
        proc = subprocess.Popen(
            [*CLI, "run", "--duration", "600s", "--set", f"imu.rate_hz={RATE_HZ:g}",
             "--speed", "10", "--bag", str(bag_dir)],
            env=_env(), stdout=subprocess.DEVNULL, stderr=ferr, start_new_session=True)
        try:
            deadline = time.monotonic() + RUN_TIMEOUT_S
            while time.monotonic() < deadline:  # progress lines come every 10 %
                if re.search(r"sim\s+[0-9.]+/600\.0 s\s+(1|2)0\.", err.read_text()):
                    break
                assert proc.poll() is None, err.read_text()
                time.sleep(0.2)
            else:
                pytest.fail("the run did not get going:\n" + err.read_text())
            os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C sends to the foreground group
            rc = proc.wait(timeout=60)
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
    text = err.read_text()
    assert rc == 128 + signal.SIGINT, text
    assert "interrupted by SIGINT" in text
    with Bag(bag_dir) as bag:
        imu = np.array([t for _tp, t, _d in bag.messages([T.IMU_RAW], raw=True)])
        assert 0 < len(imu) < 600 * RATE_HZ
        # nothing released was lost: t_1 .. t_n without a hole, and the INS had them all
        np.testing.assert_array_equal(imu, sample_times_ns(RATE_HZ, 1, len(imu) + 1))
        assert bag.count(T.INS_ERROR) > 0
    s = json.loads((bag_dir / "summary.json").read_text())
    assert s["complete"] is False and s["lost_samples"] == 0
    assert s["samples"]["imu"] == len(imu)
