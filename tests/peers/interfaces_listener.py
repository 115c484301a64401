"""Listener peer of tests/test_interfaces_e2e.py (run as its own process).

Waits for one rins_msgs/GimbalState and one sensor_msgs/Imu (reliable QoS), prints the
field values it received as one JSON line and exits 0; exits 1 after the timeout.
Usage: python interfaces_listener.py [TIMEOUT_S]
"""
from __future__ import annotations

import json
import sys
import time
from typing import Any

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu

from rins_msgs.msg import GimbalState

QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                 reliability=ReliabilityPolicy.RELIABLE)
GIMBAL_TOPIC = "/rins_test/gimbal_state"
IMU_TOPIC = "/rins_test/imu"


def _vec(v: Any) -> list[float]:
    return [v.x, v.y, v.z]


class Listener(Node):
    def __init__(self, timeout_s: float) -> None:
        super().__init__("rins_test_listener")
        self.received: dict[str, dict[str, Any]] = {}
        self._deadline = time.monotonic() + timeout_s
        self.create_subscription(GimbalState, GIMBAL_TOPIC, self._on_gimbal, QOS)
        self.create_subscription(Imu, IMU_TOPIC, self._on_imu, QOS)

    @property
    def complete(self) -> bool:
        return {"gimbal", "imu"} <= self.received.keys()

    @property
    def timed_out(self) -> bool:
        return time.monotonic() > self._deadline

    def _on_gimbal(self, msg: GimbalState) -> None:
        self.received.setdefault("gimbal", {
            "type": type(msg).__module__ + "." + type(msg).__name__,
            "stamp": [msg.header.stamp.sec, msg.header.stamp.nanosec],
            "frame_id": msg.header.frame_id,
            "cycle": msg.cycle, "step": msg.step, "phase": msg.phase,
            "time_in_step_s": msg.time_in_step_s,
            "outer_angle_rad": msg.outer_angle_rad, "inner_angle_rad": msg.inner_angle_rad,
            "outer_rate_rad_s": msg.outer_rate_rad_s, "inner_rate_rad_s": msg.inner_rate_rad_s,
            "orientation": [msg.orientation.w, msg.orientation.x,
                            msg.orientation.y, msg.orientation.z],
            "omega_vb_imu": _vec(msg.omega_vb_imu),
        })

    def _on_imu(self, msg: Imu) -> None:
        self.received.setdefault("imu", {
            "stamp": [msg.header.stamp.sec, msg.header.stamp.nanosec],
            "frame_id": msg.header.frame_id,
            "orientation_covariance_0": msg.orientation_covariance[0],
            "angular_velocity": _vec(msg.angular_velocity),
            "linear_acceleration": _vec(msg.linear_acceleration),
        })


def main() -> int:
    timeout_s = float(sys.argv[1]) if len(sys.argv) > 1 else 30.0
    rclpy.init()
    node = Listener(timeout_s)
    try:
        while rclpy.ok() and not node.complete and not node.timed_out:
            rclpy.spin_once(node, timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    print(json.dumps(node.received), flush=True)
    return 0 if node.complete else 1


if __name__ == "__main__":
    sys.exit(main())
