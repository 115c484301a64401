"""The player: a recorded bag's sensor streams back onto the ROS graph, flow controlled.

Used in-process by ``./rins replay`` (the orchestrator, :mod:`rins_tools.graph`, drives
``/clock``; on each clock step the player publishes every recorded message with a stamp
<= clock, in time order, as the original serialized bytes), and standalone as the
console script ``player``::

    player BAG [--speed X|max] [--wait-for NODE ...] [--ros-args ...]

which publishes ``/clock`` itself, paced at ``--speed`` (default 1) or, with
``--wait-for`` consumers (their FlowAck names, e.g. ``ins``), flow controlled against
them exactly like a run.

Replayed topics (:data:`REPLAYED`): the IMU, the gimbal (state and joint states), the
truth and the IMU temperature, and the latched IMU error model. Not replayed: ``/clock``
(generated from the flow control, ending where the recording's clock ended), the INS
outputs and diagnostics (a fresh INS makes them), ``/rins/scenario`` (the replay's own).
"""
from __future__ import annotations

import argparse
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from rins_common import topics as T
from rins_common.errors import UserError

from . import bag as B

#: Topics a player publishes from the bag (those present in it).
REPLAYED: tuple[str, ...] = (T.GIMBAL_STATE, T.GIMBAL_JOINTS, T.HEIGHT_REFERENCE, T.IMU_RAW,
                             T.TRUTH_FIX, T.TRUTH_ODOM, T.IMU_TEMPERATURE)
#: Latched topics published once at the start.
LATCHED: tuple[str, ...] = (T.IMU_ERROR_MODEL,)
#: Topics the INS needs from a bag.
INS_INPUTS: tuple[str, ...] = (T.IMU_RAW, T.GIMBAL_STATE)
#: Topics the fresh INS publishes (the replay's recorder waits for them).
INS_OUTPUTS: tuple[str, ...] = (T.INS_FIX, T.INS_ODOM, T.INS_IMU, T.INS_ERROR, T.INS_ALIGNMENT,
                                T.DIAGNOSTICS)


class Player:
    """Publishes a bag's sensor topics as the clock releases them.

    Parameters
    ----------
    bag : rins_tools.bag.Bag
        An open bag; it must have IMU and gimbal data (:class:`UserError` otherwise).

    Attributes
    ----------
    end_ns : int
        Where the recording's clock ended (its last ``/clock``; else its last stamp).
    last_imu_ns, n_imu : int
        Stamp of the last IMU sample and the IMU count of the bag.
    published : int
        IMU samples published so far.
    consumers : int
        Subscriptions each replayed topic must have matched before the start (set by
        the orchestrator: the INS and the recorder).
    """

    def __init__(self, bag: B.Bag) -> None:
        bag.require(*INS_INPUTS, what="a replay feeds the IMU and gimbal streams to the INS")
        self.bag = bag
        self.topics = [t for t in REPLAYED if bag.count(t)]
        self.latched = [t for t in LATCHED if bag.count(t)]
        clock_end = bag.last_stamp(T.CLOCK)
        last_imu = bag.last_stamp(T.IMU_RAW) or 0
        self.last_imu_ns = int(last_imu)
        self.n_imu = bag.count(T.IMU_RAW)
        self.end_ns = int(max(clock_end if clock_end is not None else bag.end_ns, last_imu))
        self.published = 0
        self.consumers = 1
        self._pubs: dict[str, Any] = {}
        self._it: Iterator[tuple[str, int, Any]] | None = None
        self._next: tuple[str, int, Any] | None = None

    def required_topics(self) -> tuple[str, ...]:
        """What a recorder of the replay waits for: the replayed and the INS topics."""
        return (T.CLOCK, *self.topics, *INS_OUTPUTS)

    def setup(self, node: Any) -> None:
        """Create the publishers on ``node`` and publish the latched topics."""
        from .recorder import ros_message_class

        for topic in self.topics + self.latched:
            spec = B.TOPICS[topic]
            self._pubs[topic] = node.create_publisher(ros_message_class(spec.msgtype), topic,
                                                      spec.qos.to_rclpy())
        for topic in self.latched:
            for _t, _ns, data in self.bag.messages([topic], raw=True):
                self._pubs[topic].publish(bytes(data))
                break
        self._it = self.bag.messages(self.topics, raw=True)
        self._next = next(self._it, None)

    def ready(self) -> list[str]:
        """Replayed topics whose subscriptions are not matched yet."""
        out = []
        for topic in (T.IMU_RAW, T.GIMBAL_STATE):
            n = self._pubs[topic].get_subscription_count()
            if n < self.consumers:
                out.append(f"{topic} subscribers ({n}/{self.consumers})")
        return out

    def release(self, clock_ns: int) -> None:
        """Publish every recorded message with a stamp <= ``clock_ns``, in time order."""
        nxt = self._next
        it = self._it
        pubs = self._pubs
        imu = T.IMU_RAW
        while nxt is not None and nxt[1] <= clock_ns:
            topic, _t_ns, data = nxt
            pubs[topic].publish(bytes(data))
            if topic == imu:
                self.published += 1
            nxt = next(it, None)  # type: ignore[arg-type]
        self._next = nxt


def _parse(argv: Sequence[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="player", description=__doc__.split("\n\n")[0])
    p.add_argument("bag", help="bag directory")
    p.add_argument("--speed", default="1", help="X times real time, or max (needs --wait-for)")
    p.add_argument("--wait-for", action="append", default=[], metavar="NODE",
                   help="flow-control against this consumer's FlowAck name (repeatable)")
    return p.parse_args(list(argv))


def main(args: Sequence[str] | None = None) -> int:
    """Entry point of the ``player`` console script (standalone playback)."""
    import os

    from rclpy.utilities import remove_ros_args

    from rins_common.options import from_environ
    from rins_common.units import NS

    from .graph.flow import FlowControl, flow_window_ns
    from .graph.runtime import Graph, Signals
    from .graph.session import parse_speed

    argv = list(sys.argv if args is None else args)
    opts = _parse(remove_ros_args(argv)[1:])
    try:
        options = from_environ(os.environ)
        speed = parse_speed(opts.speed, 1.0)
        if speed is None and not opts.wait_for:
            raise UserError("--speed max needs --wait-for NODE (a consumer to pace against)")
        bag = B.Bag(opts.bag)
        player = Player(bag)
    except UserError as exc:
        print(f"player: {exc}", file=sys.stderr)
        return 2
    domain = options.domain_id if options.domain_id is not None else 0
    rate = _imu_rate(bag)
    flow = FlowControl(end_ns=player.end_ns, imu_rate_hz=rate, last_imu_ns=player.last_imu_ns,
                       window_ns=flow_window_ns(0.2, rate), speed=speed, producers={},
                       consumers=list(opts.wait_for))
    player.consumers = max(1, len(opts.wait_for))
    graph = Graph(children=[], env=dict(os.environ), log_dir=Path("."), flow=flow,
                  domain_id=domain, scenario_yaml=bag.scenario_yaml() or "", player=player,
                  executor=options.executor, trace_flow=options.trace_flow)
    print(f"player: {opts.bag}: {player.end_ns / NS:g} s, {player.n_imu} IMU samples, "
          f"domain {domain}", file=sys.stderr, flush=True)
    with Signals() as signals:
        outcome = graph.run(signals)
    print(f"player: {outcome.status}; published {player.published} IMU samples in "
          f"{outcome.wall_s:.1f} s", file=sys.stderr)
    return {"complete": 0, "interrupted": 128 + outcome.signal}.get(outcome.status, 1)


def _imu_rate(bag: B.Bag) -> float:
    """IMU rate of a bag: its stored scenario's ``imu.rate_hz``, else from the stamps."""
    import numpy as np
    import yaml

    from rins_common.units import NS

    text = bag.scenario_yaml()
    if text:
        try:
            rate = ((yaml.safe_load(text) or {}).get("imu") or {}).get("rate_hz")
            if rate:
                return float(rate)
        except (yaml.YAMLError, AttributeError):
            pass
    stamps = [t for _tp, t, _d in bag.messages([T.IMU_RAW], raw=True)][:1000]
    return NS / float(np.median(np.diff(stamps))) if len(stamps) > 1 else 100.0


if __name__ == "__main__":
    sys.exit(main())
