"""The generated rins_msgs Python types have the fields and named constants the design
promises, and their .msg text registers with rosbags (how the recorder and reports read
bags)."""
from __future__ import annotations

import pathlib

import pytest

pytestmark = pytest.mark.ros

MSG_DIR = pathlib.Path(__file__).resolve().parents[1] / "src" / "rins_msgs" / "msg"


def test_gimbal_state():
    from rins_msgs.msg import GimbalState
    assert (GimbalState.PHASE_STOP, GimbalState.PHASE_TURN) == (0, 1)
    fields = GimbalState.get_fields_and_field_types()
    assert fields == {
        "header": "std_msgs/Header", "cycle": "uint32", "step": "uint16", "phase": "uint8",
        "time_in_step_s": "double", "outer_angle_rad": "double", "inner_angle_rad": "double",
        "outer_rate_rad_s": "double", "inner_rate_rad_s": "double",
        "orientation": "geometry_msgs/Quaternion", "omega_vb_imu": "geometry_msgs/Vector3"}


def test_nav_error():
    from rins_msgs.msg import NavError
    flags = {n: getattr(NavError, n) for n in (
        "STATUS_OK", "STATUS_GIMBAL_MISSING", "STATUS_IMU_GAP", "STATUS_NONFINITE",
        "STATUS_DUPLICATE", "STATUS_BACKWARDS", "STATUS_CLOCK_JUMP", "STATUS_NO_TRUTH")}
    assert list(flags.values()) == [0, 1, 2, 4, 8, 16, 32, 64]
    fields = NavError.get_fields_and_field_types()
    assert fields["status"] == "uint16"
    assert fields["velocity_error_enu"] == "geometry_msgs/Vector3"
    for name in ("lat_error_m", "lon_error_m", "height_error_m", "lat_error_arcsec",
                 "lon_error_arcsec", "roll_error_rad", "pitch_error_rad", "heading_error_rad",
                 "radial_error_m", "radial_error_nmi"):
        assert fields[name] == "double", name
    for name in ("imu_samples", "gaps", "duplicates", "nonfinite", "backwards", "gimbal_missing"):
        assert fields[name] == "uint64", name


def test_imu_error_model():
    from rins_msgs.msg import ImuErrorModel
    assert ImuErrorModel.MISALIGNMENT_ORDER == "xy,xz,yx,yz,zx,zy"
    fields = ImuErrorModel.get_fields_and_field_types()
    assert fields["seed"] == "uint64" and fields["yaml"] == "string"
    assert fields["gyro_bias_deg_h"] == "double[3]"
    assert fields["gyro_misalignment_arcsec"] == "double[6]"
    assert fields["accel_misalignment_arcsec"] == "double[6]"
    assert fields["gyro_arw_deg_rth"] == fields["accel_vrw_ug_rthz"] == "double"
    msg = ImuErrorModel()
    assert len(msg.gyro_misalignment_arcsec) == 6 and len(msg.accel_bias_ug) == 3


def test_flow_ack():
    from rins_msgs.msg import FlowAck
    assert FlowAck.get_fields_and_field_types() == {
        "header": "std_msgs/Header", "node": "string", "stamp_ns": "int64", "count": "uint64"}


def test_rosbags_registers_the_msg_text():
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for path in sorted(MSG_DIR.glob("*.msg")):
        types.update(get_types_from_msg(path.read_text(), f"rins_msgs/msg/{path.stem}"))
    store.register(types)
    gimbal = store.types["rins_msgs/msg/GimbalState"]
    assert gimbal.PHASE_TURN == 1
    raw = store.serialize_cdr(gimbal(
        header=store.types["std_msgs/msg/Header"](
            stamp=store.types["builtin_interfaces/msg/Time"](sec=1, nanosec=2), frame_id="base_link"),
        cycle=1, step=2, phase=1, time_in_step_s=0.5, outer_angle_rad=0.1, inner_angle_rad=0.2,
        outer_rate_rad_s=0.0, inner_rate_rad_s=0.2,
        orientation=store.types["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
        omega_vb_imu=store.types["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.2)),
        "rins_msgs/msg/GimbalState")
    back = store.deserialize_cdr(raw, "rins_msgs/msg/GimbalState")
    assert (back.step, back.inner_angle_rad, back.header.frame_id) == (2, 0.2, "base_link")
    # the bytes rclpy puts on the wire are the same CDR
    from rclpy.serialization import deserialize_message

    from rins_msgs.msg import GimbalState
    wire = deserialize_message(bytes(raw), GimbalState)
    assert (wire.step, wire.inner_angle_rad, wire.header.frame_id) == (2, 0.2, "base_link")
