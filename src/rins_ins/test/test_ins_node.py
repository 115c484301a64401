"""The INS node on a private rclpy Context and ROS domain: pairing, navigation outputs,
errors against truth, flow-control acks, fault flags; bad parameters."""
from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

rclpy = pytest.importorskip("rclpy")
pytest.importorskip("rins_msgs.msg")  # built by ./rins (colcon)

from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rclpy.exceptions import ParameterException
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import Imu, NavSatFix
from std_msgs.msg import String

from rins_common import topics
from rins_common.errors import UserError
from rins_common.ros_params import CLOCK_QOS, LATCHED_QOS
from rins_common.site import Site
from rins_common.testing import header_stamp_ns, spin_until
from rins_common.timing import sample_times_ns
from rins_common.units import DEG, DEG_H, NS
from rins_ins import outputs
from rins_ins.config import InsConfig
from rins_ins.navigator import Navigator
from rins_ins.node import ACK_QOS, SAMPLE_QOS, InsNode
from rins_kinematics.schedule import yuan16
from rins_kinematics.truth import Truth, earth_rate_vehicle
from rins_msgs.msg import FlowAck, GimbalState, NavError

pytestmark = pytest.mark.ros

RATE_HZ = 20.0
SCHED = yuan16()
SITE = Site(36.0, 127.0, 0.0)


@pytest.fixture
def ctx(ros_context):
    """A private rclpy Context on a private, localhost-only domain."""
    return ros_context


def set_stamp(msg, t_ns: int) -> None:
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(t_ns), NS)


class Probe:
    """Test-side node playing the producers (from the cores) and recording the INS."""

    def __init__(self, context):
        self.node = rclpy.create_node("probe", context=context)
        n = self.node
        self.clock = n.create_publisher(ClockMsg, topics.CLOCK, CLOCK_QOS)
        self.imu = n.create_publisher(Imu, topics.IMU_RAW, SAMPLE_QOS)
        self.gimbal = n.create_publisher(GimbalState, topics.GIMBAL_STATE, SAMPLE_QOS)
        self.tfix = n.create_publisher(NavSatFix, topics.TRUTH_FIX, SAMPLE_QOS)
        self.todom = n.create_publisher(Odometry, topics.TRUTH_ODOM, SAMPLE_QOS)
        self.got: dict[str, list] = {k: [] for k in ("fix", "odom", "imu", "error", "diag",
                                                     "ack")}
        for key, typ, topic, qos in (("fix", NavSatFix, topics.INS_FIX, SAMPLE_QOS),
                                     ("odom", Odometry, topics.INS_ODOM, SAMPLE_QOS),
                                     ("imu", Imu, topics.INS_IMU, SAMPLE_QOS),
                                     ("error", NavError, topics.INS_ERROR, SAMPLE_QOS),
                                     ("diag", DiagnosticArray, topics.DIAGNOSTICS, SAMPLE_QOS),
                                     ("ack", FlowAck, topics.FLOW_ACK, ACK_QOS)):
            n.create_subscription(typ, topic, self.got[key].append, qos)

    def publish_clock(self, t_ns: int) -> None:
        msg = ClockMsg()
        msg.clock.sec, msg.clock.nanosec = divmod(int(t_ns), NS)
        self.clock.publish(msg)

    def publish_samples(self, t, w, f, g, skip_gimbal=(), dup_imu=()) -> None:
        for i in range(len(t)):
            m = Imu()
            m.header.frame_id = topics.FRAME_IMU
            set_stamp(m, t[i])
            m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = w[i].tolist()
            m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z = \
                f[i].tolist()
            m.orientation_covariance[0] = -1.0
            self.imu.publish(m)
            if i in dup_imu:
                self.imu.publish(m)
            if i in skip_gimbal:
                continue
            s = GimbalState()
            set_stamp(s, t[i])
            o = s.orientation
            o.x, o.y, o.z, o.w = g.rot_vehicle_imu[i].tolist()
            v = s.omega_vb_imu
            v.x, v.y, v.z = g.omega_vi_i[i].tolist()
            self.gimbal.publish(s)

    def publish_truth(self, t_out) -> None:
        for t in t_out:
            fix = NavSatFix()
            set_stamp(fix, t)
            fix.latitude, fix.longitude, fix.altitude = 36.0, 127.0, 0.0
            self.tfix.publish(fix)
            od = Odometry()
            set_stamp(od, t)
            od.pose.pose.orientation.w = 1.0
            self.todom.publish(od)


def make_stream(n: int, gyro_bias_x_deg_h: float = 0.0):
    t = sample_times_ns(RATE_HZ, 0, n + 1)
    dth, dv = Truth(SCHED, SITE).increments(t)
    dt = np.diff(t)[:, None] / NS
    dth[:, 0] += gyro_bias_x_deg_h * DEG_H * dt[:, 0]
    return t, dth / dt, dv / dt, SCHED.state(t[1:])


def run_node(ctx, seconds: int, feed_kwargs=None, truth=True, params=(), poke=False,
             node_kwargs=None, scenario=None):
    node = InsNode(context=ctx, parameter_overrides=list(params), **(node_kwargs or {}))
    probe = Probe(ctx)
    if scenario is not None:    # latched, as the orchestrator publishes it
        probe.node.create_publisher(String, topics.SCENARIO, LATCHED_QOS).publish(
            String(data=scenario))
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    ex.add_node(probe.node)
    n = int(seconds * RATE_HZ)
    t, w, f, g = make_stream(n, 0.01)
    try:
        assert node.get_parameter("use_sim_time").value is True
        # ready: stamp -1, count 0, before any sample; and the probe is connected
        assert spin_until(ex, lambda: any(a.node == "ins" and a.stamp_ns == -1 and a.count >= 1
                                          for a in probe.got["ack"])
                          and node.count_subscribers(topics.INS_FIX) >= 1
                          and probe.imu.get_subscription_count() >= 1
                          and probe.gimbal.get_subscription_count() >= 1
                          and probe.tfix.get_subscription_count() >= 1
                          and probe.todom.get_subscription_count() >= 1)
        # ready acks count the subscriptions matched on every output (here: the probe)
        ready = [a for a in probe.got["ack"] if a.stamp_ns == -1][-1]
        assert ready.count == 1
        if scenario is not None:
            assert spin_until(ex, lambda: node.covariance_source is not None)
        probe.publish_clock(0)
        per_s = int(RATE_HZ)
        for sec in range(1, seconds + 1):
            sl = slice((sec - 1) * per_s, sec * per_s)
            probe.publish_clock(sec * NS)
            gs = type(g)(*(getattr(g, f_)[sl] for f_ in g.__dataclass_fields__))
            kw = dict(feed_kwargs or {})
            kw = {k: [i - sl.start for i in v if sl.start <= i < sl.stop] for k, v in kw.items()}
            probe.publish_samples(t[1:][sl], w[sl], f[sl], gs, **kw)
            if truth:
                probe.publish_truth([sec * NS])
            assert spin_until(ex, lambda: node.consumed >= sec * per_s - per_s // 2)
        probe.publish_clock(seconds * NS + NS)    # releases what still waits
        assert spin_until(ex, lambda: len(probe.got["error"]) >= seconds
                          and any(a.stamp_ns == t[-1] and a.count == n
                                  for a in probe.got["ack"])), (
            {k: len(v) for k, v in probe.got.items()}, node.consumed,
            [(a.stamp_ns, a.count) for a in probe.got["ack"]][-3:])
        spin_until(ex, lambda: False, timeout_s=0.3)
        if poke:
            # the orchestrator re-sends a clock when it misses an ack: it gets one, though
            # nothing is new
            before = len(probe.got["ack"])
            probe.publish_clock(seconds * NS + NS)
            assert spin_until(ex, lambda: len(probe.got["ack"]) > before)
            last = probe.got["ack"][-1]
            assert (last.stamp_ns, last.count) == (int(t[-1]), n)
    finally:
        ex.shutdown()
        node.destroy_node()
        probe.node.destroy_node()
    return probe.got, (t, w, f, g)


def test_node_navigates_publishes_and_acknowledges(ctx):
    seconds = 6
    got, (t, w, f, g) = run_node(ctx, seconds)
    # outputs at 1 Hz, stamped t_j = j s
    for key in ("fix", "odom", "imu", "error"):
        assert_array_equal([header_stamp_ns(m) for m in got[key]], np.arange(1, seconds + 1) * NS)
    # the same numbers as the batch path (Navigator on the wire increments)
    nav = Navigator(SITE, InsConfig())
    dt = np.diff(t)[:, None] / NS
    sol = nav.update(t, w * dt, f * dt, g.rot_vehicle_imu)
    assert_allclose([m.latitude for m in got["fix"]], sol.lat_rad / DEG, rtol=1e-15)
    assert_allclose([m.longitude for m in got["fix"]], sol.lon_rad / DEG, rtol=1e-15)
    assert all(m.status.status == NavSatFix().status.STATUS_FIX for m in got["fix"])
    assert all(m.position_covariance_type == NavSatFix.COVARIANCE_TYPE_UNKNOWN
               for m in got["fix"])
    q = np.array([[m.pose.pose.orientation.x, m.pose.pose.orientation.y,
                   m.pose.pose.orientation.z, m.pose.pose.orientation.w] for m in got["odom"]])
    assert_allclose(q, sol.rot_n_vehicle, atol=1e-15)
    # /rins/ins/imu: un-rotated (the turn at 30 s is not reached: Earth rate plus bias)
    wv = np.array([[m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z]
                   for m in got["imu"]])
    assert_allclose(wv, np.broadcast_to(earth_rate_vehicle(SITE) + [0.01 * DEG_H, 0, 0], wv.shape),
                    rtol=0, atol=1e-15)
    assert all(m.header.frame_id == "base_link" for m in got["imu"])
    # errors against the truth topics, with the conventions of rins_ins.outputs
    e = got["error"]
    ref = outputs.nav_errors(sol.lat_rad, sol.lon_rad, sol.height_m, sol.vel_n,
                             sol.rot_n_vehicle, outputs.TruthSample(SITE.lat_rad, SITE.lon_rad,
                                                                    SITE.height_m))
    assert_allclose([m.lat_error_m for m in e], ref["lat_error_m"], rtol=1e-12, atol=1e-12)
    assert_allclose([m.roll_error_rad for m in e], ref["roll_error_rad"], rtol=1e-12,
                    atol=1e-15)
    assert all(m.status == NavError.STATUS_OK for m in e)
    assert [m.imu_samples for m in e] == [20 * j for j in range(1, seconds + 1)]
    assert all(m.gaps == m.duplicates == m.gimbal_missing == 0 for m in e)
    # acks: at least every ACK_EVERY_SAMPLES, the last with the newest stamp and count
    acks = [a for a in got["ack"] if a.node == "ins" and a.stamp_ns >= 0]
    counts = [a.count for a in acks]
    assert counts == sorted(counts) and counts[-1] == len(t) - 1
    assert max(np.diff([0] + counts)) <= topics.ACK_EVERY_SAMPLES + RATE_HZ
    # every ack says something new (the clock messages alone release nothing here)
    pairs = [(a.stamp_ns, a.count) for a in acks]
    assert len(set(pairs)) == len(pairs)
    assert got["diag"] and got["diag"][-1].status[0].name.startswith("ins")


def test_node_flags_faults_and_missing_truth(ctx):
    got, _ = run_node(ctx, 3, feed_kwargs={"skip_gimbal": [25], "dup_imu": [47]}, truth=False,
                      poke=True)
    e = got["error"]
    assert len(e) == 3
    st = [m.status for m in e]
    assert st[1] & NavError.STATUS_GIMBAL_MISSING        # sample 26 lies in (1 s, 2 s]
    assert st[2] & NavError.STATUS_DUPLICATE             # sample 48 lies in (2 s, 3 s]
    assert all(s & NavError.STATUS_NO_TRUTH for s in st)
    assert not st[0] & (NavError.STATUS_GIMBAL_MISSING | NavError.STATUS_DUPLICATE)
    assert e[-1].gimbal_missing == 1 and e[-1].duplicates == 1
    assert all(np.isnan(m.lat_error_m) for m in e)
    # the ROS-free constants mirror the message's
    for name in ("GIMBAL_MISSING", "IMU_GAP", "NONFINITE", "DUPLICATE", "BACKWARDS",
                 "CLOCK_JUMP", "NO_TRUTH"):
        assert getattr(outputs, "STATUS_" + name) == getattr(NavError, "STATUS_" + name)


@pytest.mark.parametrize("name, value", [("output_rate_hz", 0.0), ("nav_frame", "gimbal"),
                                         ("site.latitude_deg", 95.0),
                                         ("sync_timeout_s", 2.0)])
def test_bad_parameter_is_refused(ctx, name, value):
    with pytest.raises((UserError, ParameterException), match=name.split(".")[-1]):
        InsNode(context=ctx, parameter_overrides=[Parameter(name, value=value)])


def test_main_exits_2_with_one_line_on_a_bad_parameter(ros_domain):
    p = subprocess.run([sys.executable, "-c", "import sys; from rins_ins.node import main; "
                        "sys.exit(main())", "--ros-args", "-p", "nav_frame:=gimbal"],
                       env=dict(os.environ, **ros_domain.env), capture_output=True, text=True,
                       timeout=60)
    assert p.returncode == 2
    assert "Traceback" not in p.stderr
    lines = [ln for ln in (p.stderr + p.stdout).splitlines() if "nav_frame" in ln]
    assert len(lines) == 1 and "block, vehicle" in lines[0]


def test_fix_covariance_comes_from_the_injected_model(ctx):
    """The node calls its covariance model once with the latched /rins/scenario and its
    own configuration, and fills every fix from the source it returns."""
    calls = []
    cov = np.array([[4.0, 0.5, 0.0], [0.5, 9.0, 0.0], [0.0, 0.0, 0.0]])

    def model(scenario_yaml, config):
        calls.append((scenario_yaml, config))
        return lambda t_ns: (cov * (t_ns / NS), outputs.COVARIANCE_TYPE_APPROXIMATED)

    text = "imu: {gyro: {arw_deg_rth: 0.001}}\n"
    got, _ = run_node(ctx, 3, node_kwargs={"covariance_model": model}, scenario=text)
    assert len(calls) == 1 and calls[0][0] == text and calls[0][1] == InsConfig()
    fixes = got["fix"]
    assert [m.position_covariance_type for m in fixes] == \
        [NavSatFix.COVARIANCE_TYPE_APPROXIMATED] * 3
    assert_allclose([m.position_covariance for m in fixes],
                    [cov.reshape(9) * j for j in (1, 2, 3)], rtol=1e-15)
