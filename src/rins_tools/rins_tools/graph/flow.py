"""The orchestrator's side of the flow-control protocol (ROS-free; the nodes' side is in
``rins_common.topics``).

1. Ready: every producer acks ``stamp_ns = -1`` with ``count`` >= the number of
   consumers (its sample topic is matched), every consumer acks ``stamp_ns = -1``, and
   ``/clock`` is matched by every node. Only then does simulated time start.
2. The clock never runs more than the window ``W`` ahead of the slowest consumer's
   newest acknowledged IMU stamp. ``W = min(FLOW_WINDOW_S, ins.sync_timeout_s) - one
   IMU period`` (:func:`flow_window_ns`): the INS gives up waiting for a sample's gimbal
   partner once the newest time it has seen (clock or IMU) is ``sync_timeout_s`` past it,
   so the clock must never get that far ahead of what the INS still has to pair. Queues
   (depth ``SAMPLE_QUEUE_DEPTH``) are far deeper than ``W``: nothing can be dropped.
3. ``--speed X``: the clock steps along the IMU stamps at X times real time (one step
   per sample at low rates, so latency stays one sample; at least 4 ms wall apart);
   ``max``: the clock follows the acks as fast as the slowest consumer allows.
4. End: the clock reaches the duration and every consumer has acknowledged the last IMU
   stamp (:meth:`FlowControl.done`).

:class:`FlowControl` holds no ROS object: :class:`rins_tools.graph.runtime.Graph` feeds it
the acks and publishes the clock values it returns.
"""
from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence

from rins_common import topics as T
from rins_common.timing import sample_index, stamp_ns
from rins_common.units import NS

#: Smallest wall gap between two paced clock steps [s].
MIN_TICK_WALL_S = 0.004
#: Re-publish the clock after this many wall seconds without an ack while the window is
#: full or the end is reached. Consumers answer a re-sent /clock (the same value again)
#: even with nothing new; a consumer that acks only every ACK_EVERY_SAMPLES samples
#: would otherwise never report a window smaller than that (a low IMU rate).
POKE_S = 0.003
#: Longest gap between two re-sent clocks while nothing answers [s].
POKE_MAX_S = 0.25


class FlowControl:
    """The orchestrator's side of the flow-control protocol (ROS-free).

    Parameters
    ----------
    end_ns : int
        Final clock value (the duration) [ns].
    imu_rate_hz : float
        IMU rate: paced clock steps follow its stamps.
    last_imu_ns : int
        Stamp of the last IMU sample of the run (done when every consumer has it).
    window_ns : int
        Largest lead of the clock over the slowest consumer's acknowledged stamp.
    speed : float or None
        Simulated seconds per wall second, None for ``max``.
    producers : mapping
        Ack name -> subscriptions its sample topic must have matched before the start.
    consumers : sequence of str
        Ack names of the consumers.
    """

    def __init__(self, *, end_ns: int, imu_rate_hz: float, last_imu_ns: int, window_ns: int,
                 speed: float | None, producers: Mapping[str, int],
                 consumers: Sequence[str], consumer_min: Mapping[str, int] | None = None
                 ) -> None:
        self.end_ns = int(end_ns)
        self.rate = float(imu_rate_hz)
        self.last_imu_ns = int(last_imu_ns)
        self.window_ns = max(1, int(window_ns))
        self.speed = speed
        self.producers = dict(producers)
        self.consumers = list(consumers)
        # a consumer that also publishes (the INS) is ready once its outputs are matched
        # by this many subscriptions (the recorder): what a writer sends before it has
        # matched a reader is lost, whatever the reader already sees
        self.consumer_min = dict(consumer_min or {})
        self.producer_count: dict[str, int] = {}
        self.ready: set[str] = set()
        self.acked: dict[str, tuple[int, int]] = {c: (-1, 0) for c in self.consumers}
        self.clock_ns = -1
        self.w0: float | None = None
        period_ns = NS / self.rate
        # paced: samples per clock step (1 unless the steps would come faster than 4 ms)
        self.tick_samples = 1 if speed is None else max(
            1, math.ceil(speed * MIN_TICK_WALL_S * self.rate))
        # max: publish a new clock once it can move by a quarter window (or to the end)
        self.min_step_ns = max(int(period_ns), self.window_ns // 4)
        self.last_progress_wall = time.monotonic()
        self.last_ack_wall = self.last_progress_wall
        self.last_poke_wall = 0.0
        self.pokes = 0
        self.pokes_since_ack = 0

    # -- acks
    def on_ack(self, node: str, stamp_ns: int, count: int, wall: float) -> None:
        """Record a FlowAck."""
        if stamp_ns < 0:
            if node in self.producers:
                self.producer_count[node] = int(count)
                if count >= self.producers[node]:
                    self.ready.add(node)
            elif node in self.acked and count >= self.consumer_min.get(node, 0):
                self.ready.add(node)
            return
        if node in self.acked:
            old = self.acked[node]
            if stamp_ns > old[0] or count > old[1]:
                self.last_progress_wall = wall
                self.last_ack_wall = wall
            self.acked[node] = (max(old[0], int(stamp_ns)), max(old[1], int(count)))
            self.ready.add(node)

    def missing_ready(self) -> list[str]:
        """Nodes whose ready ack (with enough matched subscriptions) is missing."""
        out = []
        for p, need in self.producers.items():
            if p not in self.ready:
                have = self.producer_count.get(p)
                out.append(p if have is None else f"{p} ({have}/{need} subscribers matched)")
        out += [c for c in self.consumers if c not in self.ready]
        return out

    # -- clock
    def start(self, wall: float) -> None:
        self.w0 = wall
        self.last_progress_wall = self.last_ack_wall = wall
        self.last_poke_wall = wall

    def slowest(self) -> tuple[str, int]:
        """(name, stamp) of the consumer furthest behind."""
        name = min(self.consumers, key=lambda c: self.acked[c][0])
        return name, self.acked[name][0]

    def limit_ns(self) -> int:
        """Largest clock allowed now."""
        if not self.consumers:
            return self.end_ns
        return max(0, self.slowest()[1]) + self.window_ns

    # -- the IMU grid (the clock loop calls these thousands of times a second: the
    # plain-integer forms of rins_common.timing)
    def _t(self, k: int) -> int:
        """Stamp t_k [ns]."""
        return stamp_ns(self.rate, k)

    def _k(self, t_ns: int) -> int:
        """Largest k with t_k <= t_ns (0 before the first sample)."""
        return sample_index(self.rate, t_ns)

    def _paced_ns(self, wall: float) -> int:
        assert self.w0 is not None and self.speed is not None
        sim_ns = int((wall - self.w0) * self.speed * NS)
        if sim_ns >= self.end_ns:
            return self.end_ns
        k = self._k(sim_ns)
        k -= k % self.tick_samples
        return self._t(k)

    def next_clock(self, wall: float) -> int | None:
        """The clock value to publish now, or None."""
        if self.clock_ns >= self.end_ns:
            return None
        target = self.end_ns if self.speed is None else self._paced_ns(wall)
        c = min(target, self.limit_ns(), self.end_ns)
        if c <= self.clock_ns:
            return None
        if self.speed is None and c < self.end_ns and c - max(self.clock_ns, 0) < \
                self.min_step_ns and self.clock_ns >= 0:
            return None
        return c

    def published(self, clock_ns: int, wall: float) -> None:
        if clock_ns > self.clock_ns:
            self.clock_ns = clock_ns
            self.last_progress_wall = wall

    def should_poke(self, wall: float) -> bool:
        """Whether to re-publish the clock: the consumers have not acknowledged what it
        released, nothing came for :data:`POKE_S`, and the clock cannot move on its own
        (window full or end reached)."""
        if self.clock_ns < 0 or self.caught_up(self.released_last_imu_ns()):
            return False
        # back off while nothing answers (a node busy compiling, a loaded machine):
        # POKE_S, 2 POKE_S, 4 POKE_S, ... up to 0.25 s; the next ack resets it
        unanswered = self.pokes_since_ack if self.last_poke_wall > self.last_ack_wall else 0
        wait = min(POKE_MAX_S, POKE_S * (2 ** min(unanswered, 16)))
        if wall - max(self.last_ack_wall, self.last_poke_wall) < wait:
            return False
        blocked = self.clock_ns >= self.end_ns or self.limit_ns() <= self.clock_ns or (
            self.speed is None and self.limit_ns() - self.clock_ns < self.min_step_ns)
        if blocked:
            self.pokes_since_ack = unanswered + 1
            self.last_poke_wall = wall
            self.pokes += 1
        return blocked

    def wake_in(self, wall: float) -> float:
        """Wall seconds until the next paced step is due (max mode: a short poll)."""
        if self.speed is None or self.w0 is None or self.clock_ns >= self.end_ns:
            return POKE_S
        k = self._k(max(self.clock_ns, 0))
        k_next = k - k % self.tick_samples + self.tick_samples
        t_next = min(self._t(k_next), self.end_ns)
        if t_next > self.limit_ns():
            return POKE_S  # the window holds the next step: an ack (or a poke) comes first
        due = self.w0 + t_next / NS / self.speed
        return min(POKE_S, max(0.0, due - wall))

    def released_last_imu_ns(self) -> int:
        """Stamp of the newest IMU sample the clock has released (-1: none)."""
        if self.clock_ns < 0:
            return -1
        k = self._k(self.clock_ns)
        return self._t(k) if k > 0 else -1

    def released_samples(self) -> int:
        """IMU samples the clock has released (producers must have published them)."""
        return max(0, self._k(max(self.clock_ns, 0)))

    def caught_up(self, stamp_ns: int | None = None) -> bool:
        """Every consumer has acknowledged ``stamp_ns`` (default: the last IMU stamp)."""
        target = self.last_imu_ns if stamp_ns is None else stamp_ns
        return all(self.acked[c][0] >= target for c in self.consumers)

    def done(self) -> bool:
        return self.clock_ns >= self.end_ns and self.caught_up()


def flow_window_ns(sync_timeout_s: float, imu_rate_hz: float) -> int:
    """``min(FLOW_WINDOW_S, sync_timeout_s)`` less one IMU period, in ns (see the module
    docstring: keeps the INS from declaring a gimbal sample missing that is only late)."""
    w = min(T.FLOW_WINDOW_S, sync_timeout_s) * NS - NS / imu_rate_hz
    return max(int(NS / imu_rate_hz), int(w))


__all__ = ["FlowControl", "flow_window_ns", "MIN_TICK_WALL_S", "POKE_S", "POKE_MAX_S"]
