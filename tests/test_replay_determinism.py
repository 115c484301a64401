"""``./rins replay``: a recorded run's IMU, gimbal and truth into a fresh INS node.

With unchanged parameters the replayed /rins/ins/error equals the original to 1e-9 (here
even bit for bit: same inputs, same deterministic core); an ``ins.*`` override reaches
the INS; other keys are refused.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from numpy.testing import assert_allclose

pytest.importorskip("rclpy")
pytest.importorskip("rins_msgs.msg")  # built by ./rins (colcon)

from rins_common import topics as T
from rins_tools.bag import Bag
from rins_tools.summary import CONTRACT_KEYS

pytestmark = pytest.mark.ros

CLI = [sys.executable, "-m", "rins_tools.cli"]
RATE_HZ = 20.0
DURATION_S = 90.0
TIMEOUT_S = 240

FIELDS = ("lat_error_m", "lon_error_m", "height_error_m", "lat_error_arcsec",
          "lon_error_arcsec", "roll_error_rad", "pitch_error_rad", "heading_error_rad",
          "radial_error_m")


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env.pop("ROS_DOMAIN_ID", None)
    return env


def _errors(bag_dir) -> tuple[np.ndarray, np.ndarray]:
    with Bag(bag_dir) as bag:
        rows = [(t, *(getattr(m, f) for f in FIELDS), m.velocity_error_enu.x,
                 m.velocity_error_enu.y, m.velocity_error_enu.z)
                for _tp, t, m in bag.messages([T.INS_ERROR])]
    a = np.array(rows, dtype=float)
    return a[:, 0].astype(np.int64), a[:, 1:]


@pytest.fixture(scope="module")
def original(tmp_path_factory):
    bag = tmp_path_factory.mktemp("orig") / "bag"
    proc = subprocess.run([*CLI, "run", "--duration", f"{DURATION_S:g}s", "--set",
                           f"imu.rate_hz={RATE_HZ:g}", "--bag", str(bag)],
                          env=_env(), capture_output=True, text=True, timeout=TIMEOUT_S)
    assert proc.returncode == 0, proc.stderr
    return bag


def _replay(bag, out, *args):
    return subprocess.run([*CLI, "replay", str(bag), "--bag", str(out), *args], env=_env(),
                          capture_output=True, text=True, timeout=TIMEOUT_S)


def test_replay_reproduces_the_ins_errors(original, tmp_path):
    out, js = tmp_path / "replay", tmp_path / "replay.json"
    proc = _replay(original, out, "--json", str(js))
    assert proc.returncode == 0, proc.stderr
    t0, e0 = _errors(original)
    t1, e1 = _errors(out)
    np.testing.assert_array_equal(t1, t0)
    # 1e-9 m / rad is the contract's bound; equal inputs through the same core give
    # identical numbers, so any difference is a lost, duplicated or reordered sample
    assert_allclose(e1, e0, rtol=0, atol=1e-9)
    with Bag(original) as a, Bag(out) as b:
        assert [bytes(d) for *_x, d in a.messages([T.INS_ERROR], raw=True)] == \
               [bytes(d) for *_x, d in b.messages([T.INS_ERROR], raw=True)]
        for topic in (T.IMU_RAW, T.GIMBAL_STATE, T.TRUTH_FIX, T.INS_FIX):
            assert b.count(topic) == a.count(topic) > 0, topic
    s = json.loads(js.read_text())
    assert set(CONTRACT_KEYS) <= set(s) and s["mode"] == "replay"
    assert s["lost_samples"] == 0 and s["samples"]["imu"] == int(DURATION_S * RATE_HZ)


def test_an_ins_override_reaches_the_ins(original, tmp_path):
    out = tmp_path / "replay"
    proc = _replay(original, out, "--set", "ins.initial_position_error_m=[0,100,0]")
    assert proc.returncode == 0, proc.stderr
    _t0, e0 = _errors(original)
    _t1, e1 = _errors(out)
    # 100 m north at t = 0: the latitude error starts there (it then oscillates with the
    # Schuler period, 84 min, so after 1 s it has hardly moved: 100 m cos(w_s t))
    assert e1[0, 0] - e0[0, 0] == pytest.approx(100.0, abs=0.01)
    with Bag(out) as b:
        import yaml
        assert yaml.safe_load(b.scenario_yaml())["ins"]["initial_position_error_m"] == \
            [0.0, 100.0, 0.0]


def test_only_ins_keys_may_change(original, tmp_path):
    proc = _replay(original, tmp_path / "replay", "--set", "imu.gyro.bias_deg_h=[1,0,0]")
    assert proc.returncode == 2
    assert "only ins.* keys" in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "replay").exists()
