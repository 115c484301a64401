"""The recorder: every rins topic, as received, into an MCAP rosbag2 bag (own process).

Console script ``recorder`` (``install/rins_tools/lib/rins_tools/recorder``)::

    recorder --bag DIR [--scenario-file FILE] [--require TOPIC ...] [--name NAME]
             [--nice N] [--compression zstd|lz4|none] [--ros-args ...]

* Raw (serialized) subscriptions to every topic of :data:`rins_tools.bag.TOPICS` except
  flow-control traffic, plus any other ``/rins/...`` topic that appears later; the CDR
  bytes go to the bag untouched, stamped with the message's own ``header.stamp`` (sim
  time), so a bag's payloads are exactly what the nodes published.
* ``/rins/scenario``: the resolved scenario YAML given with ``--scenario-file`` is written
  as the first message (t = 0); the orchestrator publishes the same text latched.
* Flow control, consumer side (see ``rins_common.topics``): a ready ack
  (``stamp_ns = -1``) every 0.2 s wall until the first IMU sample, sent only once every
  ``--require`` topic has a matched publisher (nothing is published into the void); then
  an ack with the newest IMU stamp and the IMU count every ``ACK_EVERY_SAMPLES`` samples,
  when the newest sample the clock released is in, on a ``/clock`` step while samples are
  unacknowledged, and on a re-sent ``/clock`` (the same value again: the orchestrator
  misses an ack).
* The pending chunk is flushed to disk every second (wall), so a bag whose recorder is
  killed can be recovered up to then (``rins_tools.bag.recover``). Chunks are compressed
  (``--compression``, zstd by default).
* A write that fails (the disk is full, or any other OS error) stops the recording at
  once: the bag is closed complete up to its last whole chunk (``rins_tools.bag_storage``),
  one line says ``recorder: error: writing DIR: <reason> at t=<s> s (<n> IMU samples
  recorded)`` and the exit status is :data:`EXIT_WRITE_ERROR`.
* ``--nice N``: lower its own CPU priority by N. The orchestrator passes
  :data:`PACED_NICE` at a paced ``--speed``: the recorder is not on the path from an IMU
  stamp to the INS output (flow control keeps it lossless however late it runs), so on
  a machine with fewer cores than processes the nodes of that path go first.
* SIGINT/SIGTERM: drain (keep receiving until nothing arrived for 0.3 s, at most 5 s),
  close the bag (index, metadata.yaml with ``custom_data`` rins.*), exit 0. A failing
  publisher does not stop it: it records whatever keeps arriving.

Exit status: 0 bag closed; 2 bad arguments (e.g. the bag directory exists); 1 the bag
could not be written; :data:`EXIT_WRITE_ERROR` (3) a write failed, the bag was closed
up to the failure.
"""
from __future__ import annotations

import argparse
import importlib
import os
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from rins_common import topics as T
from rins_common.errors import UserError

from . import bag as B

#: Name of the recorder in its flow acks (the orchestrator waits for it).
NODE_NAME = "recorder"
#: Wall seconds between flushes of the pending MCAP chunk.
FLUSH_PERIOD_S = 1.0
#: Drain on stop: quiet period and upper bound, wall seconds.
DRAIN_QUIET_S = 0.3
DRAIN_MAX_S = 5.0
#: Wall seconds between ready acks, and between looks for new topics.
READY_PERIOD_S = 0.2
DISCOVER_PERIOD_S = 1.0
#: ``--nice`` the orchestrator gives the recorder at a paced ``--speed`` (not at max,
#: where it is as much on the critical path as any node).
PACED_NICE = 10
#: Exit status after a failed write (the orchestrator turns it into its one-line error).
EXIT_WRITE_ERROR = 3


def ros_message_class(msgtype: str) -> Any:
    """The rclpy message class of ``pkg/msg/Name``."""
    pkg, _msg, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


class Recorder:
    """The recorder's node and bag (one instance per process).

    Parameters
    ----------
    context : rclpy.context.Context
        An initialised context.
    bag_dir : Path
        Bag directory to create.
    scenario_yaml : str or None
        Resolved scenario written on /rins/scenario.
    require : sequence of str
        Topics that must have a matched publisher before the ready ack goes out.
    name : str
        Node name, also the ``node`` of the flow acks.
    """

    def __init__(self, context: Any, bag_dir: Path, scenario_yaml: str | None,
                 require: Sequence[str] = (), name: str = NODE_NAME,
                 custom: dict[str, str] | None = None,
                 compression: str = B.S.DEFAULT_COMPRESSION) -> None:
        from rclpy.node import Node

        from rins_msgs.msg import FlowAck

        self._FlowAck = FlowAck
        self.name = name
        self.writer = B.BagWriter(bag_dir, compression)
        self.custom = dict(custom or {})
        self.node = Node(name, context=context)
        self.log = self.node.get_logger()
        self._subs: dict[str, Any] = {}
        self.require = [t for t in require if t not in B.NOT_RECORDED]
        self.imu_count = 0
        self.imu_newest_ns = -1
        self.clock_ns = 0
        self.since_ack = 0
        self.last_rx_wall = time.monotonic()
        self.first_clock_wall: float | None = None
        self.messages = 0
        self.ready_sent = False
        self.ack_pub = self.node.create_publisher(FlowAck, T.FLOW_ACK, B.ACK_QOS.to_rclpy())
        if scenario_yaml is not None:
            self.writer.add_topic(T.SCENARIO)
            String = B.message_class("std_msgs/msg/String")
            self.writer.write_msg(T.SCENARIO, 0, String(data=scenario_yaml))
        for topic, spec in B.TOPICS.items():
            if topic not in B.NOT_RECORDED:
                self._subscribe(topic, spec.msgtype, spec.qos)

    # -- subscriptions
    def _subscribe(self, topic: str, msgtype: str, qos: B.QosSpec) -> None:
        try:
            cls = ros_message_class(msgtype)
        except (ImportError, AttributeError, ValueError):
            self.log.warning(f"not recording {topic}: message type {msgtype} not available")
            return
        try:
            self.writer.add_topic(topic, msgtype, qos)
        except Exception as exc:
            self.log.warning(f"not recording {topic} ({msgtype}): {exc}")
            return
        self._subs[topic] = self.node.create_subscription(
            cls, topic, self._callback(topic, msgtype), qos.to_rclpy(), raw=True)

    def _callback(self, topic: str, msgtype: str) -> Callable[[bytes], None]:
        write = self.writer.write_raw
        if topic == T.IMU_RAW:
            def on_imu(data: bytes) -> None:
                t_ns = B.cdr_stamp_ns(data)
                write(topic, t_ns, data)
                self.messages += 1
                self.last_rx_wall = time.monotonic()
                self.imu_count += 1
                step = t_ns - self.imu_newest_ns if self.imu_newest_ns >= 0 else t_ns
                if t_ns > self.imu_newest_ns:
                    self.imu_newest_ns = t_ns
                self.since_ack += 1
                # every ACK_EVERY_SAMPLES samples, and as soon as the newest sample the
                # clock released is in (the next one would lie beyond the clock)
                if self.since_ack >= T.ACK_EVERY_SAMPLES or t_ns + step > self.clock_ns:
                    self.ack()
            return on_imu
        if topic == T.CLOCK:
            def on_clock(data: bytes) -> None:
                t_ns = B.cdr_stamp_ns(data)
                write(topic, t_ns, data)
                self.messages += 1
                self.last_rx_wall = time.monotonic()
                if self.first_clock_wall is None:
                    self.first_clock_wall = self.last_rx_wall
                # the same clock again: the orchestrator re-sends it because it misses
                # an ack, so answer; otherwise only with samples not yet acknowledged (an
                # ack repeating the last one costs the orchestrator a wake-up for nothing)
                repeat = t_ns == self.clock_ns
                self.clock_ns = max(self.clock_ns, t_ns)
                if self.imu_count and (self.since_ack or repeat):
                    self.ack()
            return on_clock
        if msgtype == "tf2_msgs/msg/TFMessage":
            def on_tf(data: bytes) -> None:
                t_ns = B.tf_stamp_ns(data)
                write(topic, self.clock_ns if t_ns is None else t_ns, data)
                self.messages += 1
                self.last_rx_wall = time.monotonic()
            return on_tf
        if B.has_stamp(msgtype):
            def on_stamped(data: bytes) -> None:
                write(topic, B.cdr_stamp_ns(data), data)
                self.messages += 1
                self.last_rx_wall = time.monotonic()
            return on_stamped

        def on_other(data: bytes) -> None:
            write(topic, self.clock_ns, data)
            self.messages += 1
            self.last_rx_wall = time.monotonic()
        return on_other

    def discover(self) -> None:
        """Subscribe to ``/rins/...`` topics that appeared and are not recorded yet."""
        for topic, types in self.node.get_topic_names_and_types():
            if (topic in self._subs or topic in B.NOT_RECORDED or not types
                    or not (topic.startswith("/rins/") or topic == T.DIAGNOSTICS)):
                continue
            self._subscribe(topic, types[0], B.SAMPLE_QOS)
            if topic in self._subs:
                self.log.info(f"recording {topic} ({types[0]}), which appeared during the run")

    # -- flow control
    def matched(self) -> list[str]:
        """Required topics still without a matched publisher."""
        return [t for t in self.require
                if t in self._subs and self._subs[t].get_publisher_count() == 0]

    def ack(self, ready: bool = False) -> None:
        msg = self._FlowAck()
        wall = time.time_ns()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(wall, 1_000_000_000)
        msg.node = self.name
        msg.stamp_ns = -1 if ready else max(self.imu_newest_ns, 0)
        msg.count = 0 if ready else self.imu_count
        self.ack_pub.publish(msg)
        self.since_ack = 0

    def close(self) -> None:
        if self.first_clock_wall is not None:
            self.custom.setdefault("rins.wall_s",
                                   f"{self.last_rx_wall - self.first_clock_wall:.6f}")
        for k, v in self.custom.items():
            self.writer._writer.set_custom_data(k, v)
        self.writer.close()


def _parse(argv: Sequence[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="recorder", description=__doc__.split("\n\n")[0])
    p.add_argument("--bag", required=True, help="bag directory to create (must not exist)")
    p.add_argument("--scenario-file", default=None,
                   help="resolved scenario YAML to store on /rins/scenario")
    p.add_argument("--require", action="append", default=[], metavar="TOPIC",
                   help="topic that must have a publisher before the ready ack (repeatable)")
    p.add_argument("--name", default=NODE_NAME, help="node name (and flow-ack name)")
    p.add_argument("--nice", type=int, default=0, choices=range(0, 20), metavar="N",
                   help="lower the recorder's CPU priority by N (0-19; default 0)")
    p.add_argument("--custom", action="append", default=[], metavar="KEY=VALUE",
                   help="custom_data entry of metadata.yaml (repeatable)")
    p.add_argument("--compression", default=B.S.DEFAULT_COMPRESSION, choices=B.S.COMPRESSIONS,
                   help="MCAP chunk compression (default %(default)s)")
    return p.parse_args(list(argv))


def main(args: Sequence[str] | None = None) -> int:
    """Entry point of the ``recorder`` console script."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from rins_common.ros_params import freeze_heap

    from .process import start

    ps = start("recorder", _parse, args)
    if ps is None:
        return 2
    argv, opts, options, stop = ps.argv, ps.opts, ps.options, ps.stop
    try:
        scenario_yaml = (Path(opts.scenario_file).read_text() if opts.scenario_file else None)
    except OSError as exc:
        print(f"recorder: cannot read --scenario-file {opts.scenario_file!r}: {exc.strerror}",
              file=sys.stderr)
        return 2
    custom = dict(item.split("=", 1) for item in opts.custom if "=" in item)
    if opts.nice:
        os.nice(opts.nice)
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    context = rclpy.get_default_context()
    rec: Recorder | None = None
    try:
        try:
            rec = Recorder(context, Path(opts.bag), scenario_yaml, opts.require, opts.name,
                           custom, opts.compression)
        except UserError as exc:
            print(f"recorder: {exc}", file=sys.stderr)
            return 2
        except B.BagWriteError as exc:
            print(f"recorder: error: {exc} at t=0.0 s (0 IMU samples recorded)",
                  file=sys.stderr)
            return EXIT_WRITE_ERROR
        freeze_heap()
        return _run(rec, context, stop, options.executor)
    finally:
        if rec is not None:
            rec.node.destroy_node()
        rclpy.try_shutdown()


def _close(rec: Recorder, status: int) -> int:
    """Close the bag (after a failed write: up to its last whole chunk); the exit status."""
    try:
        rec.close()
    except B.BagWriteError:
        status = EXIT_WRITE_ERROR          # no room even for the summary; said below
    except Exception as exc:
        print(f"recorder: cannot close the bag: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1
    failed = rec.writer.failed
    if failed is not None:
        imu = rec.writer.counts.get(T.IMU_RAW, 0)
        t_s = max(rec.writer.last_good_end_ns, 0) / 1e9
        print(f"recorder: error: {failed} at t={t_s:.1f} s ({imu} IMU samples recorded)",
              file=sys.stderr, flush=True)
        return EXIT_WRITE_ERROR
    return status


def _run(rec: Recorder, context: Any, stop: dict[str, int], executor_kind: str) -> int:
    from rins_common.ros_params import make_executor

    executor = make_executor(context, executor_kind)
    executor.add_node(rec.node)
    now = time.monotonic()
    next_ready = next_flush = next_discover = now
    waiting_logged = now + 5.0
    status = 0
    try:
        while not stop["signal"]:
            executor.spin_once(timeout_sec=0.05)
            if rec.writer.failed is not None:   # raised in a callback the executor caught
                raise rec.writer.failed
            now = time.monotonic()
            if rec.imu_count == 0 and now >= next_ready:
                missing = rec.matched()
                if not missing:
                    rec.ack(ready=True)
                    rec.ready_sent = True
                elif now >= waiting_logged:
                    rec.log.info("waiting for publishers on " + ", ".join(missing))
                    waiting_logged = now + 5.0
                next_ready = now + READY_PERIOD_S
            if now >= next_flush:
                rec.writer.flush()
                next_flush = now + FLUSH_PERIOD_S
            if now >= next_discover:
                rec.discover()
                next_discover = now + DISCOVER_PERIOD_S
        # Drain: what is already on its way still goes into the bag.
        deadline = time.monotonic() + DRAIN_MAX_S
        rec.last_rx_wall = max(rec.last_rx_wall, time.monotonic() - DRAIN_QUIET_S / 2)
        while time.monotonic() < deadline and time.monotonic() - rec.last_rx_wall < DRAIN_QUIET_S:
            executor.spin_once(timeout_sec=0.02)
        if rec.imu_count:
            rec.ack()
    except B.BagWriteError:
        status = EXIT_WRITE_ERROR
    except Exception as exc:
        print(f"recorder: recording failed: {type(exc).__name__}: {exc}", file=sys.stderr)
        status = 1
    finally:
        executor.shutdown(timeout_sec=0.5)
        status = _close(rec, status)
    total = sum(rec.writer.counts.values())
    print(f"recorder: wrote {total} messages ({rec.imu_count} IMU) to {rec.writer.path}",
          file=sys.stderr, flush=True)
    return status


if __name__ == "__main__":
    sys.exit(main())
