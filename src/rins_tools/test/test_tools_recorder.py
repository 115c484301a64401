"""The recorder's node layer in-process (private rclpy Context on a private ROS domain):
ready only once a required topic has a publisher, acks of the consumer side of the flow
control, raw bytes stamped with their header stamps, the stored scenario, the close."""
from __future__ import annotations

import time

import pytest

rclpy = pytest.importorskip("rclpy")
pytest.importorskip("rins_msgs.msg")  # built by ./rins (colcon)

from rclpy.context import Context
from rclpy.node import Node

from rins_common import topics as T
from rins_common.ros_params import make_executor
from rins_tools import bag as B
from rins_tools.recorder import Recorder

pytestmark = pytest.mark.ros

NS = 1_000_000_000


@pytest.fixture
def graph(ros_domain, tmp_path):
    """A recorder and a fake producer node, each in its own context, on one executor each."""
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu

    from rins_msgs.msg import FlowAck

    contexts = []
    for _ in range(2):
        c = Context()
        rclpy.init(context=c, domain_id=ros_domain.domain_id)
        contexts.append(c)
    rec = Recorder(contexts[0], tmp_path / "bag", "name: t\nduration_s: 1.0\n",
                   require=[T.IMU_RAW], custom={"rins.mode": "run"})
    peer = Node("fake_producer", context=contexts[1])
    acks: list[tuple[str, int, int]] = []
    peer.create_subscription(FlowAck, T.FLOW_ACK, lambda m: acks.append(
        (m.node, m.stamp_ns, m.count)), B.ACK_QOS.to_rclpy())
    ex = [make_executor(contexts[0]), make_executor(contexts[1])]
    ex[0].add_node(rec.node)
    ex[1].add_node(peer)

    def spin(seconds: float, until=lambda: False) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end and not until():
            for e in ex:
                e.spin_once(timeout_sec=0.005)
            if rec.imu_count == 0 and not rec.matched():
                rec.ack(ready=True)

    yield rec, peer, acks, spin, (Imu, Clock)
    for e in ex:
        e.shutdown(timeout_sec=1.0)
    rec.node.destroy_node()
    peer.destroy_node()
    for c in contexts:
        rclpy.try_shutdown(context=c)


def test_recorder_flow_acks_and_bag(graph, tmp_path):
    rec, peer, acks, spin, (Imu, Clock) = graph
    spin(2.0)
    assert rec.matched() == [T.IMU_RAW]          # nobody publishes the IMU yet: not ready
    assert not any(a[0] == "recorder" for a in acks)
    imu_pub = peer.create_publisher(Imu, T.IMU_RAW, B.SAMPLE_QOS.to_rclpy())
    clock_pub = peer.create_publisher(Clock, T.CLOCK, B.CLOCK_QOS.to_rclpy())
    spin(10.0, until=lambda: ("recorder", -1, 0) in acks)
    assert ("recorder", -1, 0) in acks
    spin(10.0, until=lambda: clock_pub.get_subscription_count() > 0)
    rate = 20
    clock = Clock()
    clock.clock.sec, clock.clock.nanosec = 0, 600_000_000  # releases samples 1..12
    clock_pub.publish(clock)
    spin(0.5)
    for k in range(1, 13):
        m = Imu()
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(k * NS // rate, NS)
        imu_pub.publish(m)
    spin(10.0, until=lambda: any(a[0] == "recorder" and a[1] == 600_000_000 for a in acks))
    mine = [a for a in acks if a[0] == "recorder" and a[1] >= 0]
    # every ACK_EVERY_SAMPLES samples, and at once when the clock step's last one is in
    assert (500_000_000, 10) in [(s, c) for _n, s, c in mine]
    assert mine[-1] == ("recorder", 600_000_000, 12)
    rec.close()
    with B.Bag(tmp_path / "bag") as bag:
        stamps = [t for _tp, t, _d in bag.messages([T.IMU_RAW], raw=True)]
        assert stamps == [k * NS // rate for k in range(1, 13)]
        assert bag.last_stamp(T.CLOCK) == 600_000_000
        assert bag.scenario_yaml() == "name: t\nduration_s: 1.0\n"
        assert bag.custom_data["rins.mode"] == "run"
        assert float(bag.custom_data["rins.wall_s"]) >= 0
