"""The built interfaces work across processes: two separate Python processes on a private
ROS domain (localhost discovery) exchange a rins_msgs/GimbalState and a sensor_msgs/Imu."""
from __future__ import annotations

import json
import math
import pathlib
import subprocess
import sys

import pytest

pytestmark = pytest.mark.ros

PEERS = pathlib.Path(__file__).resolve().parent / "peers"
TIMEOUT_S = 30.0


def test_gimbal_state_and_imu_cross_processes(ros_domain):
    listener = subprocess.Popen(
        [sys.executable, str(PEERS / "interfaces_listener.py"), str(TIMEOUT_S)],
        env=ros_domain.env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    talker = subprocess.Popen(
        [sys.executable, str(PEERS / "interfaces_talker.py"), str(TIMEOUT_S + 10)],
        env=ros_domain.env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        out, err = listener.communicate(timeout=TIMEOUT_S + 20)
        t_out, t_err = talker.communicate(timeout=20)
    finally:
        for proc in (listener, talker):
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    assert listener.returncode == 0, f"listener failed (domain {ros_domain.domain_id}):\n{err}"
    assert talker.returncode == 0, f"talker failed:\n{t_err}"

    got = json.loads(out.strip().splitlines()[-1])
    gimbal, imu = got["gimbal"], got["imu"]
    assert gimbal["type"] == "rins_msgs.msg._gimbal_state.GimbalState"
    assert gimbal["stamp"] == [1234, 500_000_000]
    assert gimbal["frame_id"] == "base_link"
    assert (gimbal["cycle"], gimbal["step"], gimbal["phase"]) == (3, 7, 1)
    assert gimbal["time_in_step_s"] == 2.5
    assert gimbal["outer_angle_rad"] == math.pi / 2
    assert gimbal["inner_angle_rad"] == -7.0 * math.pi
    assert gimbal["outer_rate_rad_s"] == 0.0
    assert gimbal["inner_rate_rad_s"] == math.radians(12.0)
    assert gimbal["orientation"] == [math.sqrt(0.5), math.sqrt(0.5), 0.0, 0.0]
    assert gimbal["omega_vb_imu"] == [0.0, 0.0, math.radians(12.0)]

    assert imu["stamp"] == [1234, 500_000_000]
    assert imu["frame_id"] == "rins_imu"
    assert imu["orientation_covariance_0"] == -1.0
    assert imu["angular_velocity"] == [7.292115e-5, 0.0, 1e-3]
    assert imu["linear_acceleration"] == [0.0, 0.0, 9.80665]
