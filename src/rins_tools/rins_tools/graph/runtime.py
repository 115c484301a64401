"""The graph runtime: one run of the node processes in simulated time.

:class:`Graph` starts the children (:mod:`.supervision`), creates the orchestrator's
own node (``/clock`` and ``/rins/scenario`` publishers, the ``/rins/flow/ack`` and
``/rins/ins/error`` subscriptions; in a replay also the player's publishers), waits until
everything is connected, then drives the clock with :class:`~.flow.FlowControl` until the
end, a signal or a failure, and stops everything in order. What happened is an
:class:`Outcome`.

A child that exits early is noticed within :data:`POLL_S`: the rest are stopped and the
run fails naming the node and its last log lines. SIGINT/SIGTERM (:class:`Signals`): the
clock stops, the consumers drain what was released (up to :data:`INTERRUPT_DRAIN_S`),
everything stops as at the end; a second signal kills at once.
"""
from __future__ import annotations

import re
import signal
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rins_common import topics as T
from rins_common.timing import sample_index
from rins_common.units import NS

from .. import bag as B
from ..recorder import EXIT_WRITE_ERROR
from ..summary import NavErrorRow
from .flow import FlowControl
from .supervision import (
    INS,
    RECORDER,
    Child,
    NodeSpec,
    describe_exit,
    first_unexpected_exit,
    kill_all,
    start_children,
    stop_in_order,
)

#: The recorder's line after a failed write (see rins_tools.recorder).
_WRITE_ERROR = re.compile(r"recorder: error: (?P<what>writing .+?) at t=(?P<t>[0-9.]+) s "
                          r"\((?P<n>\d+) IMU samples recorded\)")

#: Wall seconds allowed for every node to start and connect.
READY_TIMEOUT_S = 90.0
#: Wall seconds without any progress (clock or acks) after which the run is stalled.
STALL_TIMEOUT_S = 60.0
#: Polling period of the children [s] (a dead node is noticed within this).
POLL_S = 0.1
#: On an interrupt: wall seconds to let the consumers take what was released.
INTERRUPT_DRAIN_S = 3.0
#: After the end: wall seconds to wait for the last /rins/ins/error messages.
LAST_OUTPUTS_S = 2.0


@dataclass
class Outcome:
    """How a graph run went."""

    status: str = "complete"          # complete | interrupted | failed
    signal: int = 0                   # SIGINT/SIGTERM that interrupted it
    reason: str = ""                  # failure: what happened
    log_tail: list[str] = field(default_factory=list)
    failed_node: str = ""
    wall_s: float = 0.0               # first clock step to the end of consumption
    startup_s: float = 0.0
    clock_ns: int = 0                 # final clock
    acks: dict[str, tuple[int, int]] = field(default_factory=dict)
    released: int = 0                 # IMU samples released (producers had to publish)
    errors: list[NavErrorRow] = field(default_factory=list)  # live NavError records
    alignment: dict | None = None     # the summary's ``alignment`` (/rins/ins/alignment)
    recorder_died: bool = False


class Signals:
    """SIGINT/SIGTERM as a flag (the second one: kill at once)."""

    def __init__(self) -> None:
        self.received: list[int] = []
        self._old: dict[int, Any] = {}

    def __enter__(self) -> Signals:
        for s in (signal.SIGINT, signal.SIGTERM):
            self._old[s] = signal.signal(s, self._handler)
        return self

    def _handler(self, signum: int, _frame: Any) -> None:
        self.received.append(signum)

    def __exit__(self, *exc: object) -> None:
        for s, h in self._old.items():
            signal.signal(s, h)

    @property
    def first(self) -> int:
        return self.received[0] if self.received else 0


class Graph:
    """One run of the graph: children, the orchestrator node, the clock, the stop.

    Parameters
    ----------
    children : sequence of (NodeSpec, command)
        Processes to start.
    env : mapping
        Their environment (ROS domain set).
    log_dir : Path
        Where ``<role>.log`` go.
    flow : FlowControl
        The clock logic, with the producers and consumers of this graph.
    domain_id : int
        The ROS domain of the orchestrator's own context.
    scenario_yaml : str
        Published latched on /rins/scenario.
    progress : rins_tools.progress.Progress or None
    where : callable ``t_ns -> str``, optional
        Gimbal step text for the progress line.
    player : object, optional
        In-process producer (replay): ``ready() -> list[str]`` (what it still waits for),
        ``release(clock_ns)`` (publish what the clock releases), ``setup(node)``.
    expected_outputs : int
        NavError messages the INS will publish (the live summary waits for them).
    executor : str
        ``RuntimeOptions.executor`` (``RINS_EXECUTOR``) for the orchestrator's node.
    trace_flow : bool
        ``RuntimeOptions.trace_flow`` (``RINS_TRACE_FLOW``): every ack and clock step on
        stderr (diagnosing a graph).
    """

    def __init__(self, *, children: Sequence[tuple[NodeSpec, list[str]]],
                 env: Mapping[str, str], log_dir: Path, flow: FlowControl, domain_id: int,
                 scenario_yaml: str, progress: Any = None,
                 where: Callable[[int], str] | None = None, player: Any = None,
                 expected_outputs: int = 0, cwd: str | None = None,
                 executor: str = "events", trace_flow: bool = False) -> None:
        self.child_specs = list(children)
        self.env = dict(env)
        self.log_dir = log_dir
        self.flow = flow
        self.domain_id = domain_id
        self.scenario_yaml = scenario_yaml
        self.progress = progress
        self.where = where
        self.player = player
        self.expected_outputs = expected_outputs
        self.cwd = cwd
        self.executor_kind = executor
        self.children: list[Child] = []
        self.outcome = Outcome()
        self._trace = trace_flow
        self._radial_nmi: float | None = None

    # -- helpers
    def _say(self, text: str) -> None:
        if self.progress is not None:
            self.progress.message(text)
        else:
            print(text, file=sys.stderr, flush=True)

    def _fail_child(self, c: Child) -> None:
        o = self.outcome
        o.status = "failed"
        o.failed_node = c.name
        o.recorder_died = c.spec is RECORDER
        if o.recorder_died and c.poll() == EXIT_WRITE_ERROR:
            o.reason = self._write_error(c)
            return
        o.reason = (f"node '{c.name}' ({c.spec.executable}) stopped unexpectedly "
                    f"({describe_exit(c.poll())}) at simulated t = "
                    f"{max(self.flow.clock_ns, 0) / NS:.3f} s")
        o.log_tail = c.tail()

    def _write_error(self, c: Child) -> str:
        """The recorder's one line about a failed write, with the run's IMU total: ``writing
        DIR: no space left on device at t=... s (N of M IMU samples recorded)``."""
        total = sample_index(self.flow.rate, self.flow.last_imu_ns)
        for line in reversed(c.tail()):
            m = _WRITE_ERROR.search(line)
            if m:
                return f"{m['what']} at t={m['t']} s ({m['n']} of {total} IMU samples recorded)"
        return f"the recorder could not write the bag ({describe_exit(c.poll())})"

    def _interrupted(self, signals: Signals) -> bool:
        if not signals.received:
            return False
        self.outcome.status = "interrupted"
        self.outcome.signal = signals.first
        return True

    # -- main
    def run(self, signals: Signals) -> Outcome:
        """Start everything, run to the end (or interrupt/failure), stop everything."""
        t_start = time.monotonic()
        self.children = start_children(self.child_specs, self.env, self.log_dir, self.cwd)
        try:
            import rclpy
            from rclpy.context import Context
            from rclpy.signals import SignalHandlerOptions
        except ImportError as exc:  # pragma: no cover  (./rins always has rclpy)
            self.outcome.status = "failed"
            self.outcome.reason = f"rclpy is not available ({exc})"
            stop_in_order(self.children)
            return self.outcome
        context = Context()
        rclpy.init(context=context, domain_id=self.domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
        node = None
        executor = None
        try:
            node, executor = self._make_node(context)
            if self._wait_ready(executor, signals):
                self.outcome.startup_s = time.monotonic() - t_start
                self._drive(executor, signals)
        finally:
            self._finish(executor, signals)
            if executor is not None:
                executor.shutdown(timeout_sec=1.0)
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown(context=context)
        return self.outcome

    def _make_node(self, context: Any) -> tuple[Any, Any]:
        from rclpy.node import Node
        from rosgraph_msgs.msg import Clock
        from std_msgs.msg import String

        from rins_common.ros_params import make_executor
        from rins_msgs.msg import Alignment, FlowAck, NavError

        node = Node("rins_orchestrator", context=context)
        self._Clock = Clock
        self.clock_pub = node.create_publisher(Clock, T.CLOCK, B.CLOCK_QOS.to_rclpy())
        self.scenario_pub = node.create_publisher(String, T.SCENARIO, B.LATCHED_QOS.to_rclpy())
        self.scenario_pub.publish(String(data=self.scenario_yaml))
        node.create_subscription(FlowAck, T.FLOW_ACK, self._on_ack, B.ACK_QOS.to_rclpy())
        self.error_sub = node.create_subscription(NavError, T.INS_ERROR, self._on_error,
                                                  B.SAMPLE_QOS.to_rclpy())
        node.create_subscription(Alignment, T.INS_ALIGNMENT, self._on_alignment,
                                 B.LATCHED_QOS.to_rclpy())
        if self.player is not None:
            self.player.setup(node)
        executor = make_executor(context, self.executor_kind)
        executor.add_node(node)
        return node, executor

    def _on_ack(self, msg: Any) -> None:
        if self._trace:
            print(f"rins: flow: ack {msg.node} stamp {int(msg.stamp_ns)} count {int(msg.count)} "
                  f"(clock {self.flow.clock_ns})", file=sys.stderr, flush=True)
        self.flow.on_ack(msg.node, int(msg.stamp_ns), int(msg.count), time.monotonic())

    def _on_alignment(self, m: Any) -> None:
        from ..summary import alignment_block, alignment_report_of_msg
        self.outcome.alignment = alignment_block(alignment_report_of_msg(m))

    def _on_error(self, m: Any) -> None:
        self.outcome.errors.append(NavErrorRow.from_msg(m))
        self._radial_nmi = m.radial_error_nmi

    def _publish_clock(self, clock_ns: int) -> None:
        if self._trace:
            print(f"rins: flow: clock {int(clock_ns)}", file=sys.stderr, flush=True)
        msg = self._Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(int(clock_ns), NS)
        self.clock_pub.publish(msg)
        if self.player is not None:
            self.player.release(int(clock_ns))

    def _publish_clock_again(self) -> None:
        msg = self._Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(int(self.flow.clock_ns), NS)
        self.clock_pub.publish(msg)

    # -- start
    def _not_ready(self) -> list[str]:
        missing = self.flow.missing_ready()
        n_clock = len(self.children)
        if self.clock_pub.get_subscription_count() < n_clock:
            missing.append(f"/clock subscribers ({self.clock_pub.get_subscription_count()}/"
                           f"{n_clock})")
        if any(c.spec is INS for c in self.children) and self.error_sub.get_publisher_count() < 1:
            missing.append(f"{T.INS_ERROR} publisher")
        if self.player is not None:
            missing += self.player.ready()
        return missing

    def _wait_ready(self, executor: Any, signals: Signals) -> bool:
        deadline = time.monotonic() + READY_TIMEOUT_S
        next_poll = 0.0
        while True:
            executor.spin_once(timeout_sec=0.05)
            now = time.monotonic()
            if self._interrupted(signals):
                return False
            if now >= next_poll:
                next_poll = now + POLL_S
                dead = first_unexpected_exit(self.children)
                if dead is not None:
                    self._fail_child(dead)
                    return False
                if not self._not_ready():
                    return True
            if now > deadline:
                self.outcome.status = "failed"
                self.outcome.reason = ("the graph did not become ready within "
                                       f"{READY_TIMEOUT_S:.0f} s; still waiting for: "
                                       + ", ".join(self._not_ready()))
                return False

    # -- the clock
    def _drive(self, executor: Any, signals: Signals) -> None:
        from rins_common.ros_params import freeze_heap

        flow = self.flow
        freeze_heap()
        now = time.monotonic()
        flow.start(now)
        self._publish_clock(0)
        flow.published(0, now)
        next_poll = now + POLL_S
        while True:
            executor.spin_once(timeout_sec=flow.wake_in(time.monotonic()))
            now = time.monotonic()
            c = flow.next_clock(now)
            if c is not None:
                self._publish_clock(c)
                flow.published(c, now)
            if self._interrupted(signals) or flow.done():
                break
            if now >= next_poll:
                next_poll = now + POLL_S
                if not self._check(now):
                    break
            if flow.should_poke(now):
                # consumers ack on each clock message: ask again
                self._publish_clock_again()
        self.outcome.wall_s = time.monotonic() - (flow.w0 or now)
        if self.outcome.status == "complete":
            self._take_last_outputs(executor, signals)
        self._show_progress(force=True)
        if self.progress is not None:
            self.progress.finish()

    def _check(self, now: float) -> bool:
        """The periodic look at the run: a dead child or a stall ends it (False)."""
        dead = first_unexpected_exit(self.children)
        if dead is not None:
            self._fail_child(dead)
            return False
        flow = self.flow
        if now - flow.last_progress_wall > STALL_TIMEOUT_S:
            name, stamp = flow.slowest()
            self.outcome.status = "failed"
            self.outcome.reason = (
                f"the graph stalled: no progress for {STALL_TIMEOUT_S:.0f} s; "
                f"'{name}' acknowledged up to t = {max(stamp, 0) / NS:.3f} s, "
                f"clock at {flow.clock_ns / NS:.3f} s")
            return False
        self._show_progress()
        return True

    def _show_progress(self, force: bool = False) -> None:
        if self.progress is None:
            return
        t = max(self.flow.clock_ns, 0)
        where = self.where
        self.progress.update(t / NS, (lambda: where(t)) if where else "", self._radial_nmi,
                             force=force)

    def _take_last_outputs(self, executor: Any, signals: Signals) -> None:
        """The last NavError messages are on their way: take them (bounded wait)."""
        deadline = time.monotonic() + LAST_OUTPUTS_S
        while (len(self.outcome.errors) < self.expected_outputs
               and time.monotonic() < deadline and not signals.received):
            executor.spin_once(timeout_sec=0.05)

    # -- the stop
    def _finish(self, executor: Any, signals: Signals) -> None:
        """Interrupt drain, then stop the children in order."""
        flow = self.flow
        o = self.outcome
        if o.status == "interrupted" and executor is not None and flow.clock_ns >= 0:
            self._drain(executor, signals)
        o.clock_ns = max(flow.clock_ns, 0)
        o.acks = dict(flow.acked)
        o.released = flow.released_samples() if self.player is None else self.player.published
        if len(signals.received) >= 2:
            kill_all(self.children)
        stop_in_order(self.children, lambda: len(signals.received) >= 2)

    def _drain(self, executor: Any, signals: Signals) -> None:
        """After a signal: let the consumers take what the clock released."""
        flow = self.flow
        target = flow.released_last_imu_ns()
        deadline = time.monotonic() + INTERRUPT_DRAIN_S
        self._say(f"rins: {signal.Signals(self.outcome.signal).name}: stopping at simulated "
                  f"t = {flow.clock_ns / NS:.3f} s; letting the consumers take what was "
                  "released ...")
        while (not flow.caught_up(target) and time.monotonic() < deadline
               and len(signals.received) < 2 and first_unexpected_exit(self.children) is None):
            executor.spin_once(timeout_sec=0.05)
        t_end = time.monotonic() + 0.3
        while time.monotonic() < t_end and len(signals.received) < 2:
            executor.spin_once(timeout_sec=0.05)  # the last acks and errors


__all__ = ["Outcome", "Signals", "Graph", "READY_TIMEOUT_S", "STALL_TIMEOUT_S", "POLL_S",
           "INTERRUPT_DRAIN_S"]
