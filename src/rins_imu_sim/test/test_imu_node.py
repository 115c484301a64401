"""The IMU node on a private rclpy Context and ROS domain: flow control, stamps, counts,
the increments carried by /rins/imu/data_raw, the truth and temperature topics, the
latched error model, and bad parameters."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

rclpy = pytest.importorskip("rclpy")
pytest.importorskip("rins_msgs.msg")  # built by ./rins (colcon)

from nav_msgs.msg import Odometry
from rclpy.exceptions import ParameterException
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import Imu, NavSatFix, Temperature

from rins_common import topics
from rins_common.errors import UserError
from rins_common.ros_params import CLOCK_QOS
from rins_common.site import Site
from rins_common.testing import header_stamp_ns, spin_until
from rins_common.timing import sample_times_ns
from rins_common.units import DEG_RTH, NS, UG_RTHZ
from rins_imu_sim.config import ImuConfig
from rins_imu_sim.model import ImuModel, temperature_degc
from rins_imu_sim.node import ACK_QOS, LATCHED_QOS, SAMPLE_QOS, ImuSimNode
from rins_kinematics.schedule import yuan16
from rins_kinematics.truth import Truth
from rins_msgs.msg import FlowAck, ImuErrorModel

pytestmark = pytest.mark.ros

RATE_HZ = 20.0
IMU_PARAMS = {"seed": 5, "gyro.bias_deg_h": [0.01, 0.0, -0.02], "gyro.arw_deg_rth": 0.001,
              "gyro.misalignment_arcsec.xz": 5.0, "gyro.bias_sigma_deg_h": 0.003,
              "accel.vrw_ug_rthz": 5.0, "accel.bias_ug": [20.0, 0.0, 0.0],
              "temperature.warmup_rise_degc": 10.0}
IMU_CONFIG = {"seed": 5, "rate_hz": RATE_HZ,
              "gyro": {"bias_deg_h": [0.01, 0.0, -0.02], "arw_deg_rth": 0.001,
                       "misalignment_arcsec": {"xz": 5.0}, "bias_sigma_deg_h": 0.003},
              "accel": {"vrw_ug_rthz": 5.0, "bias_ug": [20.0, 0.0, 0.0]},
              "temperature": {"warmup_rise_degc": 10.0}}
SITE = Site(-33.9, 18.4, 30.0)


@pytest.fixture
def ctx(ros_context):
    """A private rclpy Context on a private, localhost-only domain."""
    return ros_context


class Probe:
    """Test-side node: publishes /clock, records the IMU node's output."""

    def __init__(self, context):
        self.node = rclpy.create_node("probe", context=context)
        self.imu: list[Imu] = []
        self.fix: list[NavSatFix] = []
        self.odom: list[Odometry] = []
        self.temp: list[Temperature] = []
        self.acks: list[FlowAck] = []
        self.clock = self.node.create_publisher(ClockMsg, topics.CLOCK, CLOCK_QOS)
        sub = self.node.create_subscription
        sub(Imu, topics.IMU_RAW, self.imu.append, SAMPLE_QOS)
        sub(NavSatFix, topics.TRUTH_FIX, self.fix.append, SAMPLE_QOS)
        sub(Odometry, topics.TRUTH_ODOM, self.odom.append, SAMPLE_QOS)
        sub(Temperature, topics.IMU_TEMPERATURE, self.temp.append, SAMPLE_QOS)
        sub(FlowAck, topics.FLOW_ACK, self.acks.append, ACK_QOS)

    def publish_clock(self, t_ns: int) -> None:
        msg = ClockMsg()
        msg.clock.sec, msg.clock.nanosec = divmod(t_ns, NS)
        self.clock.publish(msg)


def _overrides():
    params = [Parameter("rate_hz", value=RATE_HZ), Parameter("output_rate_hz", value=2.0),
              Parameter("site.latitude_deg", value=SITE.latitude_deg),
              Parameter("site.longitude_deg", value=SITE.longitude_deg),
              Parameter("site.height_m", value=SITE.height_m)]
    return params + [Parameter(k, value=v) for k, v in IMU_PARAMS.items()]


def test_flow_control_stamps_and_increments(ctx):
    node = ImuSimNode(context=ctx, parameter_overrides=_overrides())
    probe = Probe(ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    ex.add_node(probe.node)
    try:
        assert node.get_parameter("use_sim_time").value is True
        assert spin_until(ex, lambda: any(a.count >= 1 for a in probe.acks))
        ready = [a for a in probe.acks if a.count >= 1][0]
        assert (ready.node, ready.stamp_ns) == ("imu_sim", -1)
        assert probe.imu == []
        # (clock, IMU samples released, output-rate samples released)
        steps = [(0, 0, 0), (NS, 20, 2), (1_070_000_000, 21, 2), (1_040_000_000, 21, 2),
                 (31 * NS, 620, 62), (31 * NS + 49_999_999, 620, 62),
                 (31 * NS + 50_000_000, 621, 62)]
        for t_clock, n_imu, n_out in steps:
            probe.publish_clock(t_clock)
            assert spin_until(ex, lambda: len(probe.imu) >= n_imu and len(probe.fix) >= n_out
                              and len(probe.odom) >= n_out and len(probe.temp) >= n_out)
        spin_until(ex, lambda: False, timeout_s=0.5)
        assert node.published == 621 and len(probe.imu) == 621
        assert len(probe.fix) == len(probe.odom) == len(probe.temp) == 62
        n_acks = len(probe.acks)
        spin_until(ex, lambda: False, timeout_s=0.6)
        assert len(probe.acks) == n_acks   # ready acks stop at the first clock
    finally:
        ex.shutdown()
        node.destroy_node()
        probe.node.destroy_node()

    t = np.array([header_stamp_ns(m) for m in probe.imu])
    assert_array_equal(t, np.arange(1, 622) * 50_000_000)
    # the core, run independently on the same keys, in one call
    t_all = sample_times_ns(RATE_HZ, 0, 622)
    truth = Truth(yuan16(), SITE).increments(t_all)
    dth, dv, _ = ImuModel(ImuConfig.from_dict(IMU_CONFIG)).measure(t_all, *truth)
    dt = np.diff(np.concatenate([[0], t])) / NS          # from consecutive stamps
    w = np.array([[m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z]
                  for m in probe.imu])
    a = np.array([[m.linear_acceleration.x, m.linear_acceleration.y,
                   m.linear_acceleration.z] for m in probe.imu])
    # (x / dt) * dt returns x to within one rounding of each operation: 1e-15 relative
    assert_allclose(w * dt[:, None], dth, rtol=1e-15, atol=0)
    assert_allclose(a * dt[:, None], dv, rtol=1e-15, atol=0)
    assert np.any(np.abs(w[600:, 2]) > 0.2)               # the turn that starts at 30 s
    m0 = probe.imu[0]
    assert m0.header.frame_id == "rins_imu" and m0.orientation_covariance[0] == -1.0
    assert_allclose(m0.angular_velocity_covariance[::4], (0.001 * DEG_RTH) ** 2 * RATE_HZ,
                    rtol=1e-12)
    assert_allclose(m0.linear_acceleration_covariance[::4], (5.0 * UG_RTHZ) ** 2 * RATE_HZ,
                    rtol=1e-12)
    assert m0.angular_velocity_covariance[1] == 0.0
    # truth and temperature at t_j = j * 0.5 s
    t_out = np.arange(1, 63) * 500_000_000
    for msgs in (probe.fix, probe.odom, probe.temp):
        assert_array_equal([header_stamp_ns(m) for m in msgs], t_out)
    assert {(m.latitude, m.longitude, m.altitude) for m in probe.fix} == {(-33.9, 18.4, 30.0)}
    assert probe.fix[0].header.frame_id == "base_link"
    assert (probe.odom[0].header.frame_id, probe.odom[0].child_frame_id) == ("map", "base_link")
    assert probe.odom[0].pose.pose.orientation.w == 1.0
    cfg = ImuConfig.from_dict(IMU_CONFIG)
    assert_allclose([m.temperature for m in probe.temp],
                    temperature_degc(cfg.temperature, t_out), rtol=1e-15)


def test_error_model_is_latched_for_late_subscribers(ctx):
    node = ImuSimNode(context=ctx, parameter_overrides=_overrides())
    late = rclpy.create_node("late", context=ctx)
    got: list[ImuErrorModel] = []
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    ex.add_node(late)
    try:
        spin_until(ex, lambda: False, timeout_s=0.3)     # published long before we join
        late.create_subscription(ImuErrorModel, topics.IMU_ERROR_MODEL, got.append,
                                 LATCHED_QOS)
        assert spin_until(ex, lambda: len(got) >= 1)
    finally:
        ex.shutdown()
        node.destroy_node()
        late.destroy_node()
    msg = got[0]
    fields = ImuModel(ImuConfig.from_dict(IMU_CONFIG)).error_model_fields()
    assert msg.seed == 5
    assert_array_equal(msg.gyro_bias_deg_h, fields["gyro_bias_deg_h"])
    assert msg.gyro_bias_deg_h[0] != 0.01        # the drawn random constant is in effect
    assert_array_equal(msg.gyro_misalignment_arcsec, [0, 5.0, 0, 0, 0, 0])
    assert msg.gyro_arw_deg_rth == 0.001 and msg.accel_vrw_ug_rthz == 5.0
    assert msg.yaml == fields["yaml"] and "bias_sigma_deg_h: 0.0" in msg.yaml


def test_bad_parameters_refuse_to_start(ctx):
    with pytest.raises(UserError, match=r"gyro\.bias_deg_h: \[0\.01, 0\.0\] is not allowed"):
        ImuSimNode(context=ctx, parameter_overrides=[
            Parameter("gyro.bias_deg_h", value=[0.01, 0.0])])
    with pytest.raises(ParameterException, match=r"rate_hz"):
        ImuSimNode(context=ctx, parameter_overrides=[Parameter("rate_hz", value=5000.0)])
    with pytest.raises(UserError, match=r"turntable\.sequence: 'yuan17'"):
        ImuSimNode(context=ctx, parameter_overrides=[
            Parameter("turntable.sequence", value="yuan17")])
    with pytest.raises(UserError, match=r"seed: 'x'"):
        ImuSimNode(context=ctx, parameter_overrides=[Parameter("seed", value="x")])
    with pytest.raises(UserError, match=r"imu\.gyro\.arw_deg_rth: unknown parameter.*did you "
                                        r"mean gyro\.arw_deg_rth"):
        ImuSimNode(context=ctx, parameter_overrides=[
            Parameter("imu.gyro.arw_deg_rth", value=0.001)])


@pytest.mark.parametrize("arg,expect", [
    ("rate_hz:=5000.0", "rate_hz: 5000.0 is out of range; expected a finite number >= 1"),
    ("gyro.misalignment_arcsec.xz:=1e9", "gyro.misalignment_arcsec.xz: 1000000000.0 is out"),
    ("accel.bias_ug:=[1.0]", "accel.bias_ug: [1.0] is not allowed"),
])
def test_main_exits_2_with_one_error_line(ros_domain, arg, expect):
    proc = subprocess.run([sys.executable, "-m", "rins_imu_sim.node", "--ros-args", "-p", arg],
                          env=ros_domain.env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2, proc.stderr
    lines = [ln for ln in (proc.stdout + proc.stderr).splitlines() if ln.strip()]
    assert len(lines) == 1 and "ERROR" in lines[0] and expect in lines[0], lines
    assert "Traceback" not in proc.stderr
