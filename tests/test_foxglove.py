"""The live view: a WebSocket client of the Foxglove protocol connects to a running
``./rins run --foxglove``, subscribes to /rins/ins/error and decodes the messages."""
from __future__ import annotations

import asyncio
import json
import socket
import struct
import subprocess
import time
from pathlib import Path

import pytest

from rins_tools import bag as B

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.ros
websockets = pytest.importorskip("websockets")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


async def _receive_errors(port: int, want: int, deadline: float) -> tuple[list, dict]:
    """Connect, subscribe to /rins/ins/error, return ``want`` decoded NavError messages."""
    while True:
        try:
            ws = await websockets.connect(f"ws://127.0.0.1:{port}",
                                          subprotocols=["foxglove.sdk.v1"])
            break
        except OSError:
            if time.monotonic() > deadline:
                raise
            await asyncio.sleep(0.2)
    async with ws:
        channels: dict = {}
        got: list = []
        while len(got) < want and time.monotonic() < deadline:
            frame = await asyncio.wait_for(ws.recv(), max(0.1, deadline - time.monotonic()))
            if isinstance(frame, str):
                msg = json.loads(frame)
                if msg["op"] == "advertise":
                    for ch in msg["channels"]:
                        channels[ch["topic"]] = ch
                    if "/rins/ins/error" in channels:
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                            {"id": 7, "channelId": channels["/rins/ins/error"]["id"]}]}))
                continue
            if frame[0] != 1:                 # 2 = the server time (our /clock)
                continue
            _op, sub_id, log_time = struct.unpack_from("<BIQ", frame, 0)
            if sub_id == 7:
                got.append((log_time, B.deserialize(frame[13:], "rins_msgs/msg/NavError")))
        return got, channels


def test_a_client_subscribes_to_the_error_topic_and_decodes_it():
    port = _free_port()
    proc = subprocess.Popen([str(ROOT / "rins"), "run", "--scenario", "ideal", "--duration", "40s",
                             "--set", "imu.rate_hz=20", "--set", "ins.output_rate_hz=2",
                             "--speed", "2", "--no-record", "--foxglove", f"127.0.0.1:{port}"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        got, channels = asyncio.run(_receive_errors(port, 6, time.monotonic() + 60))
    finally:
        out, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    assert f"live view for Foxglove on ws://127.0.0.1:{port}" in err
    ch = channels["/rins/ins/error"]
    assert (ch["encoding"], ch["schemaName"], ch["schemaEncoding"]) == (
        "cdr", "rins_msgs/msg/NavError", "ros2msg")
    assert "float64 radial_error_m" in ch["schema"]
    assert {"/tf", "/tf_static", "/robot_description", "/rins/imu/data_raw"} <= set(channels)
    assert len(got) >= 6
    stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for _t, m in got]
    assert stamps == sorted(stamps) and all(s % 500_000_000 == 0 for s in stamps)  # 2 Hz grid
    assert [t for t, _m in got] == stamps                      # logged at the message stamp
    assert all(abs(m.radial_error_m) < 0.01 for _t, m in got)  # the ideal unit's floor


def test_a_bad_address_is_exit_2():
    proc = subprocess.run([str(ROOT / "rins"), "run", "--foxglove", "host:99999", "--no-record"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert "--foxglove: 'host:99999' is not allowed; expected [HOST:]PORT" in proc.stderr


def test_the_shipped_layout_plots_fields_that_exist():
    """docs/foxglove-layout.json: valid JSON, a 3D panel on the URDF and TF, and every plotted
    path a field of its topic's type (checked against the message definitions)."""
    layout = json.loads((ROOT / "docs" / "foxglove-layout.json").read_text())
    panels = layout["configById"]
    assert panels["3D!rins"]["layers"]["urdf"]["topic"] == "/robot_description"
    store = B.typestore()
    paths = [p["value"] for k, v in panels.items() if k.startswith("Plot!") for p in v["paths"]]
    assert len(paths) >= 10
    for path in paths:
        topic, _, fields = path.partition(".")
        msgtype = B.TOPICS[topic].msgtype
        for name in fields.split("."):
            members = dict(store.fielddefs[msgtype][1])
            assert name in members, f"{path}: {name} is not a field of {msgtype}"
            kind, ref = members[name]
            msgtype = ref if isinstance(ref, str) else ref[0]
