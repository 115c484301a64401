"""Talker peer of tests/test_interfaces_e2e.py (run as its own process).

Publishes a fixed rins_msgs/GimbalState and sensor_msgs/Imu, reliable QoS, every 50 ms
until a subscriber has matched on both topics and gone again (the listener got what it
needed and exited), or until the timeout. Exit 0 when a listener was served, else 1.
Usage: python interfaces_talker.py [TIMEOUT_S]
"""
from __future__ import annotations

import math
import sys
import time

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


def gimbal_message() -> GimbalState:
    msg = GimbalState()
    msg.header.stamp.sec = 1234
    msg.header.stamp.nanosec = 500_000_000
    msg.header.frame_id = "base_link"
    msg.cycle = 3
    msg.step = 7
    msg.phase = GimbalState.PHASE_TURN
    msg.time_in_step_s = 2.5
    msg.outer_angle_rad = math.pi / 2
    msg.inner_angle_rad = -7.0 * math.pi  # unwrapped
    msg.outer_rate_rad_s = 0.0
    msg.inner_rate_rad_s = math.radians(12.0)
    # Rx(pi/2): w = x = sqrt(1/2)
    msg.orientation.w = math.sqrt(0.5)
    msg.orientation.x = math.sqrt(0.5)
    msg.omega_vb_imu.z = math.radians(12.0)
    return msg


def imu_message() -> Imu:
    msg = Imu()
    msg.header.stamp.sec = 1234
    msg.header.stamp.nanosec = 500_000_000
    msg.header.frame_id = "rins_imu"
    msg.orientation_covariance[0] = -1.0  # REP-145: no orientation estimate
    msg.angular_velocity.x = 7.292115e-5
    msg.angular_velocity.z = 1e-3
    msg.linear_acceleration.z = 9.80665
    return msg


class Talker(Node):
    def __init__(self, timeout_s: float) -> None:
        super().__init__("rins_test_talker")
        self._gimbal_pub = self.create_publisher(GimbalState, GIMBAL_TOPIC, QOS)
        self._imu_pub = self.create_publisher(Imu, IMU_TOPIC, QOS)
        self._deadline = time.monotonic() + timeout_s
        self.matched = False
        self.done = False
        self.create_timer(0.05, self._tick)

    def _tick(self) -> None:
        subs = (self._gimbal_pub.get_subscription_count(), self._imu_pub.get_subscription_count())
        if min(subs) > 0:
            self.matched = True
        elif self.matched and max(subs) == 0:
            self.done = True  # the listener has left
            return
        if time.monotonic() > self._deadline:
            self.done = True
            return
        self._gimbal_pub.publish(gimbal_message())
        self._imu_pub.publish(imu_message())


def main() -> int:
    timeout_s = float(sys.argv[1]) if len(sys.argv) > 1 else 30.0
    rclpy.init()
    node = Talker(timeout_s)
    try:
        while rclpy.ok() and not node.done:
            rclpy.spin_once(node, timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0 if node.matched else 1


if __name__ == "__main__":
    sys.exit(main())
