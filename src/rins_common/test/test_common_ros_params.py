"""rins_common.ros_params on a private rclpy Context: the nodes' single /clock subscription."""
from __future__ import annotations

import pytest

rclpy = pytest.importorskip("rclpy")

from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg

from rins_common import topics
from rins_common.ros_params import CLOCK_QOS, use_sim_clock
from rins_common.testing import spin_until
from rins_common.units import NS

pytestmark = pytest.mark.ros


def test_use_sim_clock_subscribes_once_and_drives_the_node_clock(ros_context):
    node = rclpy.create_node("sim_clock_user", context=ros_context)
    peer = rclpy.create_node("clock_source", context=ros_context)
    seen: list[tuple[int, int]] = []
    use_sim_clock(node, lambda m: seen.append((m.clock.sec * NS + m.clock.nanosec,
                                               node.get_clock().now().nanoseconds)))
    assert node.get_parameter("use_sim_time").value is True
    assert node.get_clock().ros_time_is_active
    pub = peer.create_publisher(ClockMsg, topics.CLOCK, CLOCK_QOS)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    executor.add_node(peer)
    try:
        assert spin_until(executor, lambda: pub.get_subscription_count() > 0, timeout_s=20.0)
        # rclpy's TimeSource would add a second, best-effort subscription: only ours is left
        mine = [i for i in peer.get_subscriptions_info_by_topic(topics.CLOCK)
                if i.node_name == "sim_clock_user"]
        assert len(mine) == 1
        assert mine[0].qos_profile.reliability == ReliabilityPolicy.RELIABLE
        for t_ns in (12_500_000_000, 12_505_000_000):
            msg = ClockMsg()
            msg.clock.sec, msg.clock.nanosec = divmod(t_ns, NS)
            pub.publish(msg)
        assert spin_until(executor, lambda: len(seen) == 2, timeout_s=20.0)
        # the node's own clock already shows the new time when the callback runs
        assert seen == [(12_500_000_000, 12_500_000_000), (12_505_000_000, 12_505_000_000)]
    finally:
        executor.shutdown()
        node.destroy_node()
        peer.destroy_node()
