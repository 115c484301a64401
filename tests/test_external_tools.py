"""Tools that know nothing of rins work with it.

* A separate, plain rclpy process (standard message types only, default QoS) on the
  run's ``$ROS_DOMAIN_ID`` receives ``/rins/ins/fix`` and ``/rins/imu/data_raw`` while
  ``./rins run`` runs.
* The run's bag decodes with an MCAP reader that is not rosbags (``mcap`` with
  ``mcap-ros2-support``), the rins_msgs custom types included, from the schemas the bag
  carries.
"""
from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from collections import Counter

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("rins_msgs.msg")  # built by ./rins (colcon)

from rins_common import topics as T
from rins_tools.bag import Bag

pytestmark = pytest.mark.ros

CLI = [sys.executable, "-m", "rins_tools.cli"]
RATE_HZ = 20.0
DURATION_S = 60.0

LISTENER = textwrap.dedent("""
    # A plain ROS 2 listener: standard types, default QoS, nothing from rins.
    import json, sys, time
    import rclpy
    from sensor_msgs.msg import Imu, NavSatFix

    rclpy.init()
    node = rclpy.create_node("outside_listener")
    got = {"fix": [], "imu": []}
    node.create_subscription(NavSatFix, "/rins/ins/fix", lambda m: got["fix"].append(
        [m.header.stamp.sec, m.header.stamp.nanosec, m.latitude, m.longitude, m.status.status]), 10)
    node.create_subscription(Imu, "/rins/imu/data_raw", lambda m: got["imu"].append(
        [m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id,
         m.orientation_covariance[0], m.linear_acceleration.z]), 10)
    print("READY", flush=True)
    deadline = time.monotonic() + float(sys.argv[1])
    while time.monotonic() < deadline and len(got["fix"]) < int(sys.argv[2]):
        rclpy.spin_once(node, timeout_sec=0.1)
    json.dump(got, open(sys.argv[3], "w"))
    node.destroy_node()
    rclpy.shutdown()
""")


@pytest.fixture(scope="module")
def outside_run(tmp_path_factory):
    from rins_common.domain import acquire_domain, domain_env, release_domain

    tmp = tmp_path_factory.mktemp("external")
    domain_id, lock = acquire_domain()
    try:
        env = domain_env(domain_id)  # the run uses $ROS_DOMAIN_ID as it is set
        script = tmp / "listener.py"
        script.write_text(LISTENER)
        out = tmp / "listener.json"
        listener = subprocess.Popen([sys.executable, str(script), "200", str(int(DURATION_S)),
                                     str(out)], env=env, stdout=subprocess.PIPE, text=True)
        try:
            assert listener.stdout.readline().strip() == "READY"
            bag = tmp / "bag"
            run = subprocess.run([*CLI, "run", "--duration", f"{DURATION_S:g}s", "--set",
                                  f"imu.rate_hz={RATE_HZ:g}", "--speed", "4", "--bag", str(bag)],
                                 env=env, capture_output=True, text=True, timeout=240)
            listener.wait(timeout=60)
        finally:
            if listener.poll() is None:
                listener.kill()
                listener.wait()
        yield run, bag, json.loads(out.read_text()) if out.exists() else None, domain_id
    finally:
        release_domain(lock)


def test_run_uses_the_domain_of_the_environment(outside_run):
    run, _bag, _got, domain_id = outside_run
    assert run.returncode == 0, run.stderr
    assert f"ROS domain {domain_id} ($ROS_DOMAIN_ID)" in run.stderr


def test_a_plain_rclpy_process_receives_fix_and_imu(outside_run):
    _run, _bag, got, _d = outside_run
    assert got is not None, "the listener wrote nothing"
    # default QoS (KEEP_LAST 10) may drop when it falls behind; what arrives is right
    assert len(got["fix"]) > 0 and len(got["imu"]) > 0
    sec, nsec, lat, lon, status = got["fix"][-1]
    assert lat == pytest.approx(36.0, abs=1e-3) and lon == pytest.approx(127.0, abs=1e-3)
    assert nsec == 0 and 1 <= sec <= DURATION_S and status >= 0
    sec, nsec, frame, ocov0, az = got["imu"][-1]
    assert frame == T.FRAME_IMU and ocov0 == -1.0  # REP-145: no orientation
    assert (sec * 10**9 + nsec) % (10**9 // int(RATE_HZ)) == 0  # on the IMU grid
    assert abs(az) < 20.0  # specific force of a moored IMU: about 9.8 m/s^2 on some axis


def test_bag_decodes_with_mcap_ros2_support(outside_run):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    _run, bag_dir, _got, _d = outside_run
    with Bag(bag_dir) as bag:
        expected = {t: i.count for t, i in bag.topics.items() if i.count}
    mcap_file = next(bag_dir.glob("*.mcap"))
    counts: Counter[str] = Counter()
    seen: dict[str, object] = {}
    with open(mcap_file, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        schemas = {s.name for s in reader.get_summary().schemas.values()}
        for schema, channel, _message, decoded in reader.iter_decoded_messages():
            counts[channel.topic] += 1
            seen.setdefault(schema.name, decoded)
    assert dict(counts) == expected
    assert {"rins_msgs/msg/GimbalState", "rins_msgs/msg/NavError",
            "rins_msgs/msg/ImuErrorModel", "sensor_msgs/msg/Imu"} <= schemas
    g = seen["rins_msgs/msg/GimbalState"]
    assert g.header.frame_id == T.FRAME_VEHICLE and g.step >= 1
    assert abs(g.orientation.w ** 2 + g.orientation.x ** 2 + g.orientation.y ** 2
               + g.orientation.z ** 2 - 1.0) < 1e-12
    e = seen["rins_msgs/msg/NavError"]
    assert e.imu_samples == RATE_HZ and e.status == 0  # the first output, at t = 1 s
