"""/tf and /robot_description of the turntable node: the joint transforms at the /tf stamps
equal Rx(outer), Rz(inner) of the true angles, their product is the schedule's attitude,
and the URDF arrives latched with the two joints the transforms name."""
from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

rclpy = pytest.importorskip("rclpy")
pytest.importorskip("rins_msgs.msg")  # built by ./rins (colcon)
pytest.importorskip("tf2_msgs.msg")   # third_party/tf2_msgs where the wheels lack it

from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from rins_common import topics
from rins_common.ros_params import CLOCK_QOS, TF_QOS, TF_STATIC_QOS
from rins_common.rotation import quat_mul
from rins_common.testing import header_stamp_ns, spin_until
from rins_common.units import NS
from rins_kinematics.schedule import yuan16
from rins_turntable.node import TurntableNode

pytestmark = pytest.mark.ros


def _quat(q) -> list[float]:
    return [q.x, q.y, q.z, q.w]


def test_tf_follows_the_true_joint_angles_and_the_urdf_is_latched(ros_context):
    ctx = ros_context
    node = TurntableNode(context=ctx, parameter_overrides=[
        Parameter("rate_hz", value=20.0), Parameter("turntable.tf_rate_hz", value=4.0)])
    probe = rclpy.create_node("probe", context=ctx)
    tfs: list[TFMessage] = []
    urdf: list[String] = []
    clock = probe.create_publisher(ClockMsg, topics.CLOCK, CLOCK_QOS)
    probe.create_subscription(TFMessage, topics.TF, tfs.append, TF_QOS)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    ex.add_node(probe)
    try:
        # a late subscriber still gets the URDF (transient local, as robot_state_publisher)
        probe.create_subscription(String, topics.ROBOT_DESCRIPTION, urdf.append, TF_STATIC_QOS)
        assert spin_until(ex, lambda: len(urdf) == 1)
        # 50 s: through the first turns (yaw turn 30-45 s); /tf at 4 Hz -> 200 messages
        msg = ClockMsg()
        msg.clock.sec = 50
        clock.publish(msg)
        assert spin_until(ex, lambda: len(tfs) >= 200)
        spin_until(ex, lambda: False, timeout_s=0.3)
    finally:
        ex.shutdown()
        node.destroy_node()
        probe.destroy_node()

    assert len(tfs) == 200
    t = np.array([header_stamp_ns(m.transforms[0]) for m in tfs])
    assert_array_equal(t, np.arange(1, 201) * (NS // 4))
    for m in tfs:
        (outer, inner) = m.transforms
        assert (outer.header.frame_id, outer.child_frame_id) == ("base_link", "rins_outer")
        assert (inner.header.frame_id, inner.child_frame_id) == ("rins_outer", "rins_imu")
        assert header_stamp_ns(inner) == header_stamp_ns(outer)
        tr = outer.transform.translation
        assert (tr.x, tr.y, tr.z) == (0.0, 0.0, 0.0)
    truth = yuan16().state(t)
    q_outer = np.array([_quat(m.transforms[0].transform.rotation) for m in tfs])
    q_inner = np.array([_quat(m.transforms[1].transform.rotation) for m in tfs])
    a = truth.angles_rad
    # independent of the code under test: Rx(a) = [sin(a/2), 0, 0, cos(a/2)], Rz likewise
    zeros = np.zeros(len(t))
    assert_allclose(q_outer, np.stack([np.sin(a[:, 0] / 2), zeros, zeros, np.cos(a[:, 0] / 2)], -1),
                    atol=1e-15)
    assert_allclose(q_inner, np.stack([zeros, zeros, np.sin(a[:, 1] / 2), np.cos(a[:, 1] / 2)], -1),
                    atol=1e-15)
    # the chain is the gimbal attitude (up to the quaternion sign)
    chain = quat_mul(q_outer, q_inner)
    sign = np.sign(np.sum(chain * truth.rot_vehicle_imu, axis=-1))[:, None]
    assert_allclose(chain * sign, truth.rot_vehicle_imu, atol=1e-12)
    assert np.ptp(a[:, 1]) > 3.0          # the inner (yaw) turn of step 1 is inside the window

    robot = ET.fromstring(urdf[0].data)
    joints = {j.get("name"): j for j in robot.findall("joint")}
    assert set(joints) == {"rins_outer", "rins_inner"}
    assert (joints["rins_outer"].find("parent").get("link"),
            joints["rins_outer"].find("child").get("link")) == ("base_link", "rins_outer")
    assert (joints["rins_inner"].find("parent").get("link"),
            joints["rins_inner"].find("child").get("link")) == ("rins_outer", "rins_imu")
    assert joints["rins_outer"].find("axis").get("xyz") == "1 0 0"
    assert joints["rins_inner"].find("axis").get("xyz") == "0 0 1"


def test_tf_rate_zero_publishes_no_tf(ros_context):
    node = TurntableNode(context=ros_context, parameter_overrides=[
        Parameter("turntable.tf_rate_hz", value=0.0)])
    try:
        assert node.count_publishers(topics.TF) == 0
    finally:
        node.destroy_node()


def test_the_urdf_file_is_installed():
    from rins_turntable.urdf import urdf_path
    p = urdf_path()
    assert p.is_file() and p.parent.name == "urdf"
    ET.fromstring(p.read_text())
