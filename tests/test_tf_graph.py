"""The run's /tf tree as a ROS user sees it in the bag: map -> base_link -> rins_outer ->
rins_imu (truth), map -> rins_ins/base_link (the INS), earth -> map latched, the URDF on
/robot_description; the tf2_msgs type hash is Jazzy's, so RViz and Foxglove accept it."""
from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml
from numpy.testing import assert_allclose

from rins_common.rotation import quat_mul
from rins_kinematics.schedule import yuan16
from rins_tools import bag as B

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.ros


@pytest.fixture(scope="module")
def run_bag(tmp_path_factory):
    bag = tmp_path_factory.mktemp("tf") / "bag"
    proc = subprocess.run([str(ROOT / "rins"), "run", "--scenario", "ideal", "--duration", "60s",
                           "--set", "imu.rate_hz=20", "--set", "ins.output_rate_hz=2",
                           "--bag", str(bag)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return bag


def _q(tf) -> np.ndarray:
    r = tf.transform.rotation
    return np.array([r.x, r.y, r.z, r.w])


def test_tf_tree_and_urdf_in_the_bag(run_bag):
    by_pair: dict[tuple[str, str], dict[int, object]] = {}
    with B.Bag(run_bag) as bag:
        for _topic, _t, msg in bag.messages(["/tf"]):
            for tf in msg.transforms:
                stamp = tf.header.stamp.sec * 10**9 + tf.header.stamp.nanosec
                by_pair.setdefault((tf.header.frame_id, tf.child_frame_id), {})[stamp] = tf
        (static,) = [m for _tp, _t, m in bag.messages(["/tf_static"])]
        (urdf,) = [m.data for _tp, _t, m in bag.messages(["/robot_description"])]
    assert set(by_pair) == {("map", "base_link"), ("base_link", "rins_outer"),
                            ("rins_outer", "rins_imu"), ("map", "rins_ins/base_link")}
    assert len(by_pair[("base_link", "rins_outer")]) == 600          # 10 Hz for 60 s
    assert len(by_pair[("map", "base_link")]) == 120                 # truth output rate (2 Hz)
    assert len(by_pair[("map", "rins_ins/base_link")]) == 120        # INS output rate
    assert [(t.header.frame_id, t.child_frame_id) for t in static.transforms] == [("earth", "map")]
    assert '<joint name="rins_outer"' in urdf and '<joint name="rins_inner"' in urdf
    # the chain at common stamps is the block's true attitude in map (moored: ENU)
    common = sorted(set(by_pair[("map", "base_link")]) & set(by_pair[("base_link", "rins_outer")]))
    assert len(common) == 120
    chain = np.array([quat_mul(quat_mul(_q(by_pair[("map", "base_link")][t]),
                                        _q(by_pair[("base_link", "rins_outer")][t])),
                               _q(by_pair[("rins_outer", "rins_imu")][t])) for t in common])
    truth = yuan16().rot_vehicle_imu(np.array(common))
    sign = np.sign(np.sum(chain * truth, axis=-1))[:, None]
    assert_allclose(chain * sign, truth, atol=1e-12)
    # the ideal INS sits on the truth: position to the floor, attitude to micro-radians
    ins = by_pair[("map", "rins_ins/base_link")]
    tru = by_pair[("map", "base_link")]
    for t in common:
        p, q = ins[t].transform.translation, tru[t].transform.translation
        assert_allclose([p.x, p.y, p.z], [q.x, q.y, q.z], atol=1e-3)
        assert abs(abs(np.dot(_q(ins[t]), _q(tru[t]))) - 1.0) < 1e-10


def test_tf2_msgs_type_hash_is_jazzys(run_bag):
    from rosbags.typesys import Stores, get_typestore

    meta = yaml.safe_load((run_bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    hashes = {t["topic_metadata"]["name"]: t["topic_metadata"]["type_description_hash"]
              for t in meta["topics_with_message_count"]}
    jazzy = get_typestore(Stores.ROS2_JAZZY).hash_rihs01("tf2_msgs/msg/TFMessage")
    assert hashes["/tf"] == hashes["/tf_static"] == jazzy
    # the interface this environment built or has (third_party/ or a Jazzy install)
    from ament_index_python.packages import get_package_share_directory
    desc = Path(get_package_share_directory("tf2_msgs")) / "msg" / "TFMessage.json"
    assert f'"hash_string": "{jazzy}"' in desc.read_text()


def test_bag_is_compressed_and_decodes_with_mcap(run_bag):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    f = next(run_bag.glob("*.mcap"))
    with open(f, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        chunks = reader.get_summary().chunk_indexes
        assert chunks and all(c.compression == "zstd" for c in chunks)
        tfs = [m for _s, ch, _m, m in reader.iter_decoded_messages(topics=["/tf"])]
    assert tfs and tfs[0].transforms[0].header.frame_id in ("map", "base_link")
