"""The live view: the run's topics over the Foxglove WebSocket protocol (own process).

Console script ``foxglove_bridge`` (``install/rins_tools/lib/rins_tools/foxglove_bridge``)::

    foxglove_bridge [--host HOST] [--port PORT] [--ros-args ...]

``./rins run --foxglove [HOST:]PORT`` starts it beside the nodes; the Foxglove app (Open
connection -> Foxglove WebSocket -> ``ws://HOST:PORT``) or any client of the protocol
then sees every topic of :data:`rins_tools.bag.TOPICS` while the run goes on, with the
layout shipped in ``docs/foxglove-layout.json``.

* One raw (serialized) subscription per topic; the CDR bytes go to a foxglove-sdk channel
  of encoding ``cdr`` whose schema is the topic's ``ros2msg`` definition (the same text a
  bag carries), so nothing is decoded or re-encoded here.
* Messages are logged with their own stamps (simulated time) and ``/clock`` is broadcast
  as the server time, so Foxglove's timeline follows the simulation.
* It is a viewer, not a consumer of the flow control: the graph never waits for it, and a
  client that falls behind misses messages (KEEP_LAST queues) instead of slowing the run.
* SIGINT/SIGTERM: the server is stopped and the node destroyed; exit 0.

Exit status: 0 stopped; 2 bad arguments or the port cannot be opened.
"""
from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from typing import Any

from rins_common import topics as T
from rins_common.errors import UserError

from . import bag as B

NODE_NAME = "foxglove_bridge"
DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8765


def parse_address(text: str) -> tuple[str, int]:
    """``[HOST:]PORT`` -> ``(host, port)``; UserError naming the value otherwise."""
    host, _, port = text.rpartition(":")
    host = host.strip("[]") or DEFAULT_HOST
    try:
        n = int(port)
    except ValueError:
        n = -1
    if not 0 < n < 65536 or not host:
        raise UserError(f"--foxglove: {text!r} is not allowed; expected [HOST:]PORT with "
                        "PORT 1-65535, e.g. 8765 or 0.0.0.0:8765")
    return host, n


class FoxgloveBridge:
    """The bridge's node, server and channels (one instance per process).

    Parameters
    ----------
    context : rclpy.context.Context
        An initialised context.
    host, port : str, int
        Where the WebSocket server listens.
    """

    def __init__(self, context: Any, host: str, port: int) -> None:
        import foxglove
        from rclpy.node import Node

        self._fg = foxglove
        self.ctx = foxglove.Context()
        self.server = foxglove.start_server(
            name="rins", host=host, port=port, context=self.ctx,
            capabilities=[foxglove.Capability.Time])
        self.node = Node(NODE_NAME, context=context)
        self.channels: dict[str, Any] = {}
        self._subs = []
        for topic, spec in B.TOPICS.items():
            if topic != T.FLOW_ACK:
                self._bridge(topic, spec)

    def _bridge(self, topic: str, spec: B.TopicSpec) -> None:
        from .recorder import ros_message_class

        text, _ = B.typestore().generate_msgdef(spec.msgtype, ros_version=2)
        schema = self._fg.Schema(name=spec.msgtype, encoding="ros2msg", data=text.encode())
        channel = self._fg.Channel(topic, message_encoding="cdr", schema=schema,
                                   context=self.ctx)
        self.channels[topic] = channel
        self._subs.append(self.node.create_subscription(
            ros_message_class(spec.msgtype), topic, self._forward(topic, spec.msgtype, channel),
            spec.qos.to_rclpy(), raw=True))

    def _forward(self, topic: str, msgtype: str, channel: Any) -> Callable[[bytes], None]:
        stamped = B.has_stamp(msgtype)
        is_tf = msgtype == "tf2_msgs/msg/TFMessage"
        server = self.server
        last = {"t": 0}

        def forward(data: bytes) -> None:
            t = B.cdr_stamp_ns(data) if stamped else (B.tf_stamp_ns(data) if is_tf else None)
            if t is None:
                t = last["t"]
            channel.log(bytes(data), log_time=t)
            if topic == T.CLOCK:
                last["t"] = t
                server.broadcast_time(t)
        return forward

    def close(self) -> None:
        """Stop the server and destroy the node."""
        self.server.stop()
        self.node.destroy_node()


def _parse(argv: Sequence[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="foxglove_bridge", description=__doc__.split("\n\n")[0])
    p.add_argument("--host", default=DEFAULT_HOST, help="address to listen on (default %(default)s)")
    p.add_argument("--port", type=int, default=DEFAULT_PORT, help="port (default %(default)s)")
    return p.parse_args(list(argv))


def main(args: Sequence[str] | None = None) -> int:
    """Entry point of the ``foxglove_bridge`` console script."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from rins_common.ros_params import make_executor

    from .process import start

    ps = start("foxglove_bridge", _parse, args)
    if ps is None:
        return 2
    opts, options, stop = ps.opts, ps.options, ps.stop
    rclpy.init(args=ps.argv, signal_handler_options=SignalHandlerOptions.NO)
    try:
        try:
            bridge = FoxgloveBridge(rclpy.get_default_context(), opts.host, opts.port)
        except RuntimeError as exc:          # foxglove-sdk: the port cannot be bound
            print(f"foxglove_bridge: cannot serve on {opts.host}:{opts.port}: {exc}",
                  file=sys.stderr)
            return 2
        print(f"foxglove_bridge: serving {len(bridge.channels)} topics on "
              f"ws://{opts.host}:{bridge.server.port}", file=sys.stderr, flush=True)
        executor = make_executor(rclpy.get_default_context(), options.executor)
        executor.add_node(bridge.node)
        try:
            while not stop["signal"]:
                executor.spin_once(timeout_sec=0.1)
        finally:
            executor.shutdown(timeout_sec=0.5)
            bridge.close()
        return 0
    finally:
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
