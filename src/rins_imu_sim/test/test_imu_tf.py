"""/tf and /tf_static of the IMU node: ``earth -> map`` is the site in ECEF (checked with
the closed-form WGS-84 formula written here), ``map -> base_link`` the moored vehicle at
the map origin, level, heading east, at every truth output stamp."""
from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

rclpy = pytest.importorskip("rclpy")
pytest.importorskip("rins_msgs.msg")  # built by ./rins (colcon)
pytest.importorskip("tf2_msgs.msg")

from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMsg
from tf2_msgs.msg import TFMessage

from rins_common import topics
from rins_common.ros_params import CLOCK_QOS, TF_QOS, TF_STATIC_QOS
from rins_common.testing import header_stamp_ns, spin_until
from rins_common.units import NS
from rins_imu_sim.node import ImuSimNode

pytestmark = pytest.mark.ros

LAT, LON, H = -33.9, 18.4, 30.0


def _ecef(lat_deg: float, lon_deg: float, h: float) -> list[float]:
    a, f = 6378137.0, 1 / 298.257223563
    e2 = f * (2 - f)
    lat, lon = math.radians(lat_deg), math.radians(lon_deg)
    n = a / math.sqrt(1 - e2 * math.sin(lat) ** 2)
    return [(n + h) * math.cos(lat) * math.cos(lon), (n + h) * math.cos(lat) * math.sin(lon),
            (n * (1 - e2) + h) * math.sin(lat)]


def _rotate(q, v):
    x, y, z, w = q
    u = np.array([x, y, z])
    return v + 2 * np.cross(u, np.cross(u, v) + w * v)


def test_static_earth_to_map_and_truth_map_to_base_link(ros_context):
    node = ImuSimNode(context=ros_context, parameter_overrides=[
        Parameter("rate_hz", value=10.0), Parameter("output_rate_hz", value=2.0),
        Parameter("site.latitude_deg", value=LAT), Parameter("site.longitude_deg", value=LON),
        Parameter("site.height_m", value=H)])
    probe = rclpy.create_node("probe", context=ros_context)
    tfs: list[TFMessage] = []
    static: list[TFMessage] = []
    clock = probe.create_publisher(ClockMsg, topics.CLOCK, CLOCK_QOS)
    probe.create_subscription(TFMessage, topics.TF, tfs.append, TF_QOS)
    probe.create_subscription(TFMessage, topics.TF_STATIC, static.append, TF_STATIC_QOS)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
    ex.add_node(probe)
    try:
        assert spin_until(ex, lambda: len(static) == 1)      # latched: arrives by itself
        msg = ClockMsg()
        msg.clock.sec = 5
        clock.publish(msg)
        assert spin_until(ex, lambda: len(tfs) >= 10)
        spin_until(ex, lambda: False, timeout_s=0.3)
    finally:
        ex.shutdown()
        node.destroy_node()
        probe.destroy_node()

    (em,) = static[0].transforms
    assert (em.header.frame_id, em.child_frame_id) == ("earth", "map")
    t = em.transform.translation
    assert_allclose([t.x, t.y, t.z], _ecef(LAT, LON, H), atol=1e-6)
    r = em.transform.rotation
    q = [r.x, r.y, r.z, r.w]
    lat, lon = math.radians(LAT), math.radians(LON)
    east = [-math.sin(lon), math.cos(lon), 0.0]
    up = [math.cos(lat) * math.cos(lon), math.cos(lat) * math.sin(lon), math.sin(lat)]
    assert_allclose(_rotate(q, np.array([1.0, 0, 0])), east, atol=1e-12)
    assert_allclose(_rotate(q, np.array([0, 0, 1.0])), up, atol=1e-12)

    assert len(tfs) == 10
    assert_array_equal([header_stamp_ns(m.transforms[0]) for m in tfs],
                       np.arange(1, 11) * (NS // 2))
    for m in tfs:
        (mb,) = m.transforms
        assert (mb.header.frame_id, mb.child_frame_id) == ("map", "base_link")
        p, r = mb.transform.translation, mb.transform.rotation
        assert_allclose([p.x, p.y, p.z], 0.0, atol=1e-8)
        assert_allclose(abs(r.w), 1.0, atol=1e-15)
