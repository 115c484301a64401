"""The IMU node on a moving vehicle (``vehicle.motion: transit``): the increments are
:class:`~rins_kinematics.truth.VehicleTruth`'s through the error model, the truth topics
and ``/tf map -> base_link`` the vehicle's state (checked against the kinematics core and,
for the map pose, a closed-form WGS-84 ECEF offset written here); bad vehicle keys refuse
to start."""
from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

rclpy = pytest.importorskip("rclpy")
pytest.importorskip("rins_msgs.msg")  # built by ./rins (colcon)
pytest.importorskip("tf2_msgs.msg")

from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import Imu, NavSatFix
from tf2_msgs.msg import TFMessage

from rins_common import topics
from rins_common.errors import UserError
from rins_common.ros_params import CLOCK_QOS, SAMPLE_QOS, TF_QOS
from rins_common.rotation import quat_conj, quat_rotate
from rins_common.site import Site
from rins_common.testing import header_stamp_ns, spin_until
from rins_common.timing import sample_times_ns
from rins_common.units import DEG, NS
from rins_imu_sim.config import ImuConfig
from rins_imu_sim.model import ImuModel
from rins_imu_sim.node import ImuSimNode
from rins_kinematics.schedule import yuan16
from rins_kinematics.truth import VehicleTruth, vehicle_truth_state
from rins_kinematics.vehicle import Vehicle, VehicleConfig

pytestmark = pytest.mark.ros

SITE = Site(36.0, 127.0, 5.0)
VEHICLE = {"motion": "transit", "heading_deg": 45.0, "speed_kn": 20.0, "sea_state": "rough"}
RATE_HZ, OUT_HZ, SECONDS = 10.0, 2.0, 4


def _ecef(lat: float, lon: float, h: float) -> np.ndarray:
    a, f = 6378137.0, 1 / 298.257223563
    e2 = f * (2 - f)
    n = a / math.sqrt(1 - e2 * math.sin(lat) ** 2)
    return np.array([(n + h) * math.cos(lat) * math.cos(lon),
                     (n + h) * math.cos(lat) * math.sin(lon), (n * (1 - e2) + h) * math.sin(lat)])


def _overrides(vehicle=VEHICLE, **extra):
    params = {"rate_hz": RATE_HZ, "output_rate_hz": OUT_HZ, "seed": 3,
              "gyro.bias_deg_h": [0.01, 0.0, -0.02], "site.latitude_deg": SITE.latitude_deg,
              "site.longitude_deg": SITE.longitude_deg, "site.height_m": SITE.height_m,
              **{f"vehicle.{k}": v for k, v in vehicle.items()}, **extra}
    return [Parameter(k, value=v) for k, v in params.items()]


def _run(ctx):
    node = ImuSimNode(context=ctx, parameter_overrides=_overrides())
    probe = rclpy.create_node("probe", context=ctx)
    got: dict[str, list] = {"imu": [], "fix": [], "odom": [], "tf": []}
    subs = [probe.create_subscription(typ, topic, got[kind].append, qos)
            for kind, typ, topic, qos in (("imu", Imu, topics.IMU_RAW, SAMPLE_QOS),
                                          ("fix", NavSatFix, topics.TRUTH_FIX, SAMPLE_QOS),
                                          ("odom", Odometry, topics.TRUTH_ODOM, SAMPLE_QOS),
                                          ("tf", TFMessage, topics.TF, TF_QOS))]
    clock = probe.create_publisher(ClockMsg, topics.CLOCK, CLOCK_QOS)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    ex.add_node(probe)
    n_imu, n_out = int(RATE_HZ * SECONDS), int(OUT_HZ * SECONDS)
    try:
        # both sides matched before the clock starts (volatile topics)
        assert spin_until(ex, lambda: all(sub.get_publisher_count() > 0 for sub in subs)
                          and node._imu_pub.get_subscription_count() > 0
                          and node._tf_pub.get_subscription_count() > 0)
        spin_until(ex, lambda: False, timeout_s=0.2)
        msg = ClockMsg()
        msg.clock.sec = SECONDS
        clock.publish(msg)
        assert spin_until(ex, lambda: len(got["imu"]) >= n_imu and len(got["tf"]) >= n_out
                          and len(got["fix"]) >= n_out and len(got["odom"]) >= n_out)
    finally:
        ex.shutdown()
        node.destroy_node()
        probe.destroy_node()
    return got


def test_vehicle_truth_topics_and_increments(ros_context):
    got = _run(ros_context)
    vehicle = Vehicle(VehicleConfig.from_dict(VEHICLE), SITE)
    # increments: VehicleTruth through the same error model, in one call
    t_all = sample_times_ns(RATE_HZ, 0, int(RATE_HZ * SECONDS) + 1)
    truth = VehicleTruth(yuan16(), vehicle).increments(t_all)
    cfg = ImuConfig.from_dict({"rate_hz": RATE_HZ, "seed": 3,
                               "gyro": {"bias_deg_h": [0.01, 0.0, -0.02]}})
    dth, _dv, _ = ImuModel(cfg).measure(t_all, *truth)
    w = np.array([[m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z]
                  for m in got["imu"]])
    assert_allclose(w / RATE_HZ, dth, rtol=1e-14, atol=1e-20)
    # truth topics at the output stamps
    t_out = np.arange(1, int(OUT_HZ * SECONDS) + 1) * int(NS / OUT_HZ)
    s = vehicle_truth_state(vehicle, t_out)
    assert_array_equal([header_stamp_ns(m) for m in got["fix"]], t_out)
    fix = np.array([(m.latitude, m.longitude, m.altitude) for m in got["fix"]])
    assert_allclose(fix[:, :2], np.stack([s.lat_rad, s.lon_rad], 1) / DEG, rtol=0, atol=1e-13)
    assert_allclose(fix[:, 2], s.height_m, rtol=0, atol=1e-12)
    assert np.ptp(fix[:, 2]) > 0.1                                   # heave
    q = np.array([[m.pose.pose.orientation.x, m.pose.pose.orientation.y,
                   m.pose.pose.orientation.z, m.pose.pose.orientation.w] for m in got["odom"]])
    assert_allclose(np.abs(np.sum(q * s.rot_n_vehicle, axis=1)), 1.0, atol=1e-15)
    v_b = np.array([[m.twist.twist.linear.x, m.twist.twist.linear.y, m.twist.twist.linear.z]
                    for m in got["odom"]])
    assert_allclose(quat_rotate(q, v_b), s.vel_n, rtol=0, atol=1e-12)   # REP-105 child frame
    assert_allclose(np.linalg.norm(s.vel_n[:, :2], axis=1), 20 * 1852 / 3600, rtol=0.004)
    # /tf map -> base_link: the ECEF offset from the site in the site's ENU axes
    lat0, lon0 = SITE.lat_rad, SITE.lon_rad
    east = np.array([-math.sin(lon0), math.cos(lon0), 0.0])
    north = np.array([-math.sin(lat0) * math.cos(lon0), -math.sin(lat0) * math.sin(lon0),
                      math.cos(lat0)])
    up = np.cross(east, north)
    r0 = _ecef(lat0, lon0, SITE.height_m)
    for m, lat, lon, h in zip(got["tf"], s.lat_rad, s.lon_rad, s.height_m):
        (tr,) = m.transforms
        assert (tr.header.frame_id, tr.child_frame_id) == ("map", "base_link")
        d = _ecef(lat, lon, h) - r0
        p = tr.transform.translation
        assert_allclose([p.x, p.y, p.z], [d @ east, d @ north, d @ up], atol=1e-6)
    assert got["tf"][-1].transforms[0].transform.translation.x > 10.0   # under way: moved
    pos = np.array([(m.pose.pose.position.x, m.pose.pose.position.y) for m in got["odom"]])
    tf_xy = np.array([(m.transforms[0].transform.translation.x,
                       m.transforms[0].transform.translation.y) for m in got["tf"]])
    assert_allclose(pos, tf_xy, atol=1e-3)      # curvilinear offset vs map: (d/R)^2-close
    assert_allclose(quat_rotate(quat_conj(q), s.vel_n), v_b, atol=1e-12)


def test_bad_vehicle_parameters_refuse_to_start(ros_context):
    with pytest.raises(UserError, match=r"vehicle\.motion: 'boat'"):
        ImuSimNode(context=ros_context, parameter_overrides=_overrides({"motion": "boat"}))
    with pytest.raises(UserError, match=r"vehicle\.roll_amplitude_deg"):
        ImuSimNode(context=ros_context, parameter_overrides=_overrides(
            {"motion": "moored", "roll_amplitude_deg": [60.0, 30.0, 1.0]}))


def test_lever_arm_on_the_moving_vehicle_is_the_batch_engines_truth(ros_context):
    """A lever arm under way: the node's truth is the batch engine's (VehicleTruth with the
    lever-arm terms), bit for bit."""
    node = ImuSimNode(context=ros_context, parameter_overrides=_overrides(
        lever_arm_m=[0.1, -0.05, 0.02]))
    try:
        t = sample_times_ns(RATE_HZ, 0, 2001)
        want = VehicleTruth(node.block_schedule, node.vehicle, (0.1, -0.05, 0.02)).increments(t)
        got = node.truth.increments(t)
        assert_array_equal(got[0], want[0])
        assert_array_equal(got[1], want[1])
        plain = VehicleTruth(node.block_schedule, node.vehicle).increments(t)[1]
        assert np.max(np.abs(got[1] - plain)) > 1e-6     # the terms are really there
    finally:
        node.destroy_node()


def test_external_height_reference_stream(ros_context):
    """With height_reference: external the node publishes one reading per IMU sample, at
    its stamp: the true height (site plus heave) plus the seeded white noise of
    HeightReference (the batch engine's readings)."""
    from geometry_msgs.msg import PointStamped

    from rins_imu_sim.height_reference import HeightReference

    node = ImuSimNode(context=ros_context, parameter_overrides=_overrides(
        height_reference="external", height_reference_noise_m=0.05))
    probe = rclpy.create_node("probe", context=ros_context)
    got: list[PointStamped] = []
    sub = probe.create_subscription(PointStamped, topics.HEIGHT_REFERENCE, got.append,
                                    SAMPLE_QOS)
    clock = probe.create_publisher(ClockMsg, topics.CLOCK, CLOCK_QOS)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
    ex.add_node(probe)
    try:
        assert spin_until(ex, lambda: sub.get_publisher_count() > 0
                          and node._height_pub.get_subscription_count() > 0)
        spin_until(ex, lambda: False, timeout_s=0.2)
        msg = ClockMsg()
        msg.clock.sec = SECONDS
        clock.publish(msg)
        assert spin_until(ex, lambda: len(got) >= RATE_HZ * SECONDS)
    finally:
        ex.shutdown()
        node.destroy_node()
        probe.destroy_node()
    t = sample_times_ns(RATE_HZ, 1, int(RATE_HZ * SECONDS) + 1)
    assert_array_equal([header_stamp_ns(m) for m in got], t)
    vehicle = Vehicle(VehicleConfig.from_dict(VEHICLE), SITE)
    expect = HeightReference(0.05, 3).measure(SITE.height_m + vehicle.heave_m(t / NS))
    assert_array_equal([m.point.z for m in got], expect)
    assert got[0].header.frame_id == "base_link"
