"""rins_tools.bag: MCAP rosbag2 write/read round trips, stamps from CDR bytes, the errors
a user gets for bad bags, and recovery of a bag whose writer died (ROS-free: rosbags)."""
from __future__ import annotations

import os

import numpy as np
import pytest
import yaml

from rins_common import topics as T
from rins_common.errors import UserError
from rins_tools import bag as B

NS = 1_000_000_000


def _imu(k: int, rate_hz: float = 10.0):
    """A sensor_msgs/Imu rosbags object stamped at sample k of ``rate_hz``."""
    from rosbags.typesys.stores.ros2_jazzy import builtin_interfaces__msg__Time as Time
    from rosbags.typesys.stores.ros2_jazzy import geometry_msgs__msg__Quaternion as Q
    from rosbags.typesys.stores.ros2_jazzy import geometry_msgs__msg__Vector3 as V
    from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__Header as H

    t_ns = round(k * NS / rate_hz)
    Imu = B.message_class("sensor_msgs/msg/Imu")
    return t_ns, Imu(header=H(stamp=Time(sec=t_ns // NS, nanosec=t_ns % NS), frame_id="rins_imu"),
                     orientation=Q(0.0, 0.0, 0.0, 1.0), orientation_covariance=np.zeros(9),
                     angular_velocity=V(1e-5 * k, 2.0, 3.0),
                     angular_velocity_covariance=np.zeros(9),
                     linear_acceleration=V(0.0, 0.0, 9.8),
                     linear_acceleration_covariance=np.zeros(9))


def _write(path, n: int = 500, flush_at: int | None = None, close: bool = True):
    w = B.BagWriter(path)
    String = B.message_class("std_msgs/msg/String")
    w.write_msg(T.SCENARIO, 0, String(data="name: test\nduration_s: 50.0\n"))
    for k in range(1, n + 1):
        t_ns, m = _imu(k)
        w.write_msg(T.IMU_RAW, t_ns, m)
        if flush_at is not None and k == flush_at:
            w.flush()
    if close:
        w.close()
    return w


def test_rins_types_are_registered_from_the_msg_files():
    store = B.typestore()
    for name in ("GimbalState", "NavError", "ImuErrorModel", "FlowAck"):
        assert f"rins_msgs/msg/{name}" in store.types
    # the NavError constants come from the .msg text
    assert store.types["rins_msgs/msg/NavError"].STATUS_NO_TRUTH == 64


def test_stamp_is_read_from_the_cdr_bytes():
    t_ns, m = _imu(7)
    data = B.serialize(m, "sensor_msgs/msg/Imu")
    assert B.cdr_stamp_ns(data) == t_ns == 700_000_000
    assert B.has_stamp("sensor_msgs/msg/Imu") and B.has_stamp("rosgraph_msgs/msg/Clock")
    assert B.has_stamp("rins_msgs/msg/GimbalState") and not B.has_stamp("std_msgs/msg/String")


def test_round_trip_counts_order_values_and_qos(tmp_path):
    _write(tmp_path / "b", n=500)
    with B.Bag(tmp_path / "b") as bag:
        assert bag.count(T.IMU_RAW) == 500
        assert bag.topics[T.IMU_RAW].msgtype == "sensor_msgs/msg/Imu"
        stamps = [t for _tp, t, _m in bag.messages([T.IMU_RAW], raw=True)]
        assert stamps == [round(k * NS / 10.0) for k in range(1, 501)]
        msgs = [m for _tp, _t, m in bag.messages([T.IMU_RAW])]
        assert msgs[41].angular_velocity.x == pytest.approx(42e-5, rel=0, abs=0)
        assert yaml.safe_load(bag.scenario_yaml())["name"] == "test"
        assert bag.last_stamp(T.IMU_RAW) == 50 * NS
        sampled = list(bag.sampled(T.IMU_RAW, 50))
        assert 50 <= len(sampled) <= 51 and sampled[-1][0] == 50 * NS
    meta = yaml.safe_load((tmp_path / "b" / "metadata.yaml").read_text())
    info = meta["rosbag2_bagfile_information"]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    qos = {t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"][0]
           for t in info["topics_with_message_count"]}
    assert qos[T.IMU_RAW]["reliability"] == "reliable"
    assert qos[T.IMU_RAW]["depth"] == T.SAMPLE_QUEUE_DEPTH
    assert qos[T.SCENARIO]["durability"] == "transient_local" and qos[T.SCENARIO]["depth"] == 1


def test_an_existing_bag_directory_is_never_overwritten(tmp_path):
    (tmp_path / "b").mkdir()
    with pytest.raises(UserError, match="already exists"):
        B.BagWriter(tmp_path / "b")


def test_require_names_what_is_missing(tmp_path):
    _write(tmp_path / "b", n=3)
    with B.Bag(tmp_path / "b") as bag:
        bag.require(T.IMU_RAW)
        with pytest.raises(UserError) as e:
            bag.require(T.IMU_RAW, T.INS_ERROR, T.GIMBAL_STATE)
    text = str(e.value)
    assert T.INS_ERROR in text and T.GIMBAL_STATE in text and "/rins/imu/data_raw (3)" in text


@pytest.mark.parametrize("case, fragment", [
    ("missing", "does not exist"),
    ("plain_dir", "is not a rosbag2 bag"),
    ("file", "is not a rosbag2 bag"),
    ("truncated", "truncated or corrupted"),
    ("unfinished", "was not finalised"),
])
def test_bad_bags_are_user_errors(tmp_path, case, fragment):
    p = tmp_path / "b"
    if case == "plain_dir":
        p.mkdir()
        (p / "notes.txt").write_text("hello")
    elif case == "file":
        p.write_text("not a bag")
    elif case == "truncated":
        _write(p, n=300)
        mcap = next(p.glob("*.mcap"))
        os.truncate(mcap, mcap.stat().st_size // 2)
    elif case == "unfinished":
        _write(p, n=300, close=False)
    with pytest.raises(UserError, match=fragment):
        with B.Bag(p) as bag:
            list(bag.messages())


def test_corrupted_chunk_is_a_user_error(tmp_path):
    p = tmp_path / "b"
    _write(p, n=3000)
    mcap = next(p.glob("*.mcap"))
    size = mcap.stat().st_size
    with open(mcap, "r+b") as f:  # scribble over the middle of the data
        f.seek(size // 3)
        f.write(b"\xff" * 4000)
    with pytest.raises(UserError, match="corrupted"):
        with B.Bag(p) as bag:
            list(bag.messages())


def test_recover_keeps_everything_flushed_before_the_crash(tmp_path):
    p = tmp_path / "b"
    w = _write(p, n=400, flush_at=250, close=False)
    w._writer.storage.bio.flush()  # what the OS has of a killed writer
    counts = B.recover(p)
    # messages up to the explicit flush are safe; the pending chunk after it is lost
    assert counts[T.IMU_RAW] == 250
    with B.Bag(p) as bag:
        stamps = [t for _tp, t, _m in bag.messages([T.IMU_RAW], raw=True)]
        assert stamps == [round(k * NS / 10.0) for k in range(1, 251)]
        assert bag.scenario_yaml().startswith("name: test")
    assert sorted(x.name for x in p.iterdir()) == ["b.mcap", "metadata.yaml"]


def test_mcap_files_decode_with_the_mcap_library(tmp_path):
    """Not only rosbags: the standard MCAP reader decodes it with the stored schemas."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    _write(tmp_path / "b", n=20)
    with open(next((tmp_path / "b").glob("*.mcap")), "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        got = [(c.topic, m.log_time, d) for _s, c, m, d in reader.iter_decoded_messages(
            topics=[T.IMU_RAW])]
    assert len(got) == 20
    assert got[4][1] == 500_000_000 and got[4][2].angular_velocity.x == pytest.approx(5e-5)

