"""The turntable node on a private rclpy Context and ROS domain: flow control, stamps,
counts and values of /rins/gimbal/state and /rins/gimbal/joint_states; bad parameters."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from numpy.testing import assert_array_equal

rclpy = pytest.importorskip("rclpy")
pytest.importorskip("rins_msgs.msg")  # built by ./rins (colcon)

from rclpy.exceptions import ParameterException
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState

from rins_common import topics
from rins_common.errors import UserError
from rins_common.ros_params import CLOCK_QOS
from rins_common.testing import header_stamp_ns, spin_until
from rins_common.units import NS
from rins_kinematics.schedule import yuan16
from rins_msgs.msg import FlowAck, GimbalState
from rins_turntable.node import ACK_QOS, SAMPLE_QOS, TurntableNode

pytestmark = pytest.mark.ros

RATE_HZ = 20.0


@pytest.fixture
def ctx(ros_context):
    """A private rclpy Context on a private, localhost-only domain."""
    return ros_context


class Probe:
    """Test-side node: publishes /clock, records the turntable's output."""

    def __init__(self, context):
        self.node = rclpy.create_node("probe", context=context)
        self.states: list[GimbalState] = []
        self.joints: list[JointState] = []
        self.acks: list[FlowAck] = []
        self.clock = self.node.create_publisher(ClockMsg, topics.CLOCK, CLOCK_QOS)
        self.node.create_subscription(GimbalState, topics.GIMBAL_STATE, self.states.append,
                                      SAMPLE_QOS)
        self.node.create_subscription(JointState, topics.GIMBAL_JOINTS, self.joints.append,
                                      SAMPLE_QOS)
        self.node.create_subscription(FlowAck, topics.FLOW_ACK, self.acks.append, ACK_QOS)

    def publish_clock(self, t_ns: int) -> None:
        msg = ClockMsg()
        msg.clock.sec, msg.clock.nanosec = divmod(t_ns, NS)
        self.clock.publish(msg)


def test_flow_control_stamps_counts_and_values(ctx):
    node = TurntableNode(context=ctx, parameter_overrides=[Parameter("rate_hz", value=RATE_HZ)])
    probe = Probe(ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    ex.add_node(probe.node)
    try:
        assert node.get_parameter("use_sim_time").value is True
        # ready acks (steady timer) report the matched subscription; nothing published yet
        assert spin_until(ex, lambda: any(a.count >= 1 for a in probe.acks))
        ready = [a for a in probe.acks if a.count >= 1][0]
        assert (ready.node, ready.stamp_ns) == ("turntable", -1)
        assert probe.states == [] and probe.joints == []
        # the clock releases samples t_k = k * 50 ms (k >= 1) up to and including its time
        steps = [(0, 0), (NS, 20), (1_070_000_000, 21), (1_070_000_000, 21), (1_040_000_000, 21),
                 (31 * NS, 620), (31 * NS + 49_999_999, 620), (31 * NS + 50_000_000, 621)]
        for t_clock, total in steps:
            probe.publish_clock(t_clock)
            assert spin_until(ex, lambda: len(probe.states) >= total
                              and len(probe.joints) >= total and node.published >= total)
        # give late duplicates a chance to show up, then check the exact totals
        spin_until(ex, lambda: False, timeout_s=0.5)
        assert node.published == 621
        assert len(probe.states) == 621 and len(probe.joints) == 621
        n_acks = len(probe.acks)
        spin_until(ex, lambda: False, timeout_s=0.6)
        assert len(probe.acks) == n_acks   # ready acks stop at the first clock
    finally:
        ex.shutdown()
        node.destroy_node()
        probe.node.destroy_node()

    t = np.array([header_stamp_ns(m) for m in probe.states])
    k = np.arange(1, 622)
    assert_array_equal(t, k * 50_000_000)
    assert_array_equal([header_stamp_ns(m) for m in probe.joints], t)
    truth = yuan16().state(t)
    assert_array_equal([m.cycle for m in probe.states], truth.cycle)
    assert_array_equal([m.step for m in probe.states], truth.step)
    assert_array_equal([m.phase for m in probe.states], truth.phase)
    assert_array_equal([m.time_in_step_s for m in probe.states], truth.time_in_step_s)
    ang = np.array([[m.outer_angle_rad, m.inner_angle_rad] for m in probe.states])
    rate = np.array([[m.outer_rate_rad_s, m.inner_rate_rad_s] for m in probe.states])
    q = np.array([[m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w]
                  for m in probe.states])
    w = np.array([[m.omega_vb_imu.x, m.omega_vb_imu.y, m.omega_vb_imu.z] for m in probe.states])
    # float64 fields carry the core's numbers unchanged
    assert_array_equal(ang, truth.angles_rad)
    assert_array_equal(rate, truth.rates_rad_s)
    assert_array_equal(q, truth.rot_vehicle_imu)
    assert_array_equal(w, truth.omega_vi_i)
    assert {m.header.frame_id for m in probe.states} == {"base_link"}
    assert all(list(m.name) == ["rins_outer", "rins_inner"] for m in probe.joints)
    assert_array_equal([list(m.position) for m in probe.joints], truth.angles_rad)
    assert_array_equal([list(m.velocity) for m in probe.joints], truth.rates_rad_s)
    # turn 1 starts at 30 s = t_600 (a boundary belongs to the later piece): k = 599 is
    # the last stop sample, k = 600 the first turning one
    assert (probe.states[599].phase, probe.states[600].phase) == (GimbalState.PHASE_TURN,
                                                                  GimbalState.PHASE_TURN)
    assert probe.states[598].phase == GimbalState.PHASE_STOP


def test_bad_parameters_refuse_to_start(ctx):
    with pytest.raises(UserError, match=r"turntable\.sequence: 'yuan17'"):
        TurntableNode(context=ctx, parameter_overrides=[
            Parameter("turntable.sequence", value="yuan17")])
    with pytest.raises(UserError, match=r"turntable\.stop_s: 0\.0 is out of range"):
        TurntableNode(context=ctx, parameter_overrides=[Parameter("turntable.stop_s", value=0.0)])
    with pytest.raises(ParameterException, match=r"turntable\.rate_deg_s"):
        TurntableNode(context=ctx, parameter_overrides=[
            Parameter("turntable.rate_deg_s", value=-12.0)])
    with pytest.raises(UserError, match=r"rate_hz: 'fast'"):
        TurntableNode(context=ctx, parameter_overrides=[Parameter("rate_hz", value="fast")])


@pytest.mark.parametrize("arg,expect", [
    ("turntable.sequence:=yuan17", "turntable.sequence: 'yuan17' is not a known sequence"),
    ("turntable.rate_deg_s:=-12.0", "turntable.rate_deg_s: -12.0 is out of range"),
    ("rate_hz:=0", "rate_hz: 0 is out of range"),
])
def test_main_exits_2_with_one_error_line(ros_domain, arg, expect):
    proc = subprocess.run([sys.executable, "-m", "rins_turntable.node", "--ros-args", "-p", arg],
                          env=ros_domain.env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2, proc.stderr
    lines = [ln for ln in (proc.stdout + proc.stderr).splitlines() if ln.strip()]
    assert len(lines) == 1 and "ERROR" in lines[0] and expect in lines[0], lines
    assert "Traceback" not in proc.stderr


def test_describe_parameters(ctx):
    node = TurntableNode(context=ctx)
    try:
        d = node.describe_parameter("turntable.rate_deg_s")
        assert d.read_only and "deg/s" in d.description
        assert d.floating_point_range[0].from_value == 0.0
        assert d.floating_point_range[0].to_value == 1000.0
        assert node.get_parameter("rate_hz").value == 100.0
        assert node.rate_hz == 100.0
        assert node.get_parameter("turntable.sequence").value == "yuan16"
    finally:
        node.destroy_node()

