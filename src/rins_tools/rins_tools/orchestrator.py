"""The orchestrator: runs the node graph in simulated time (``./rins run``, ``./rins replay``).

Process model
-------------
Every node is its own process (``turntable_node``, ``imu_sim_node``, ``ins_node`` and the
``recorder``; for a replay the INS and the recorder only, the player living in the
orchestrator's process), started from the installed console scripts
(``install/<pkg>/lib/<pkg>/<exe>``, else ``python -m <module>``) with a parameters file
each (:mod:`rins_tools.params`), in its own session and process group, with
``PR_SET_PDEATHSIG`` so that even a ``kill -9`` of the orchestrator leaves no orphan.
stdout and stderr of each go to ``<role>.log``. All share one ROS domain:
``$ROS_DOMAIN_ID`` when set (so that external tools can join), else a free private one
(:func:`rins_tools.domain.acquire_domain`), with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``.

Flow control (orchestrator side; the nodes' side is in ``rins_common.topics``)
-------------------------------------------------------------------------------
1. Ready: every producer acks ``stamp_ns = -1`` with ``count`` >= the number of
   consumers (its sample topic is matched), every consumer acks ``stamp_ns = -1``, and
   ``/clock`` is matched by every node. Only then does simulated time start.
2. The clock never runs more than the window ``W`` ahead of the slowest consumer's
   newest acknowledged IMU stamp. ``W = min(FLOW_WINDOW_S, ins.sync_timeout_s) - one
   IMU period``: the INS gives up waiting for a sample's gimbal partner once the
   newest time it has seen (clock or IMU) is ``sync_timeout_s`` past it, so the clock
   must never get that far ahead of what the INS still has to pair. Queues (depth
   ``SAMPLE_QUEUE_DEPTH``) are far deeper than ``W``: nothing can be dropped.
3. ``--speed X``: the clock steps along the IMU stamps at X times real time (one step
   per sample at low rates, so latency stays one sample; at least 4 ms wall apart);
   ``max``: the clock follows the acks as fast as the slowest consumer allows.
4. End: the clock reaches the duration, both consumers acknowledge the last IMU
   stamp, the producers and then the INS are stopped (SIGINT), the recorder last: it
   drains and closes the bag.

A child that exits early is noticed within 0.1 s: the rest are stopped, the bag is
closed (or recovered when the recorder itself died) and the run fails naming the node
and its last log lines. SIGINT/SIGTERM: the clock stops, the consumers drain what was
released, everything stops as at the end; a second signal kills at once.
"""
from __future__ import annotations

import ctypes
import math
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rins_common import topics as T
from rins_common.timing import sample_index, stamp_ns
from rins_common.units import NS

from . import bag as B
from .recorder import PACED_NICE

# ---------------------------------------------------------------------------- constants
#: Wall seconds allowed for every node to start and connect.
READY_TIMEOUT_S = 90.0
#: Wall seconds without any progress (clock or acks) after which the run is stalled.
STALL_TIMEOUT_S = 60.0
#: Smallest wall gap between two paced clock steps [s].
MIN_TICK_WALL_S = 0.004
#: Polling period of the children [s] (a dead node is noticed within this).
POLL_S = 0.1
#: Re-publish the clock after this many wall seconds without an ack while the window is
#: full or the end is reached. Consumers answer a re-sent /clock (the same value again)
#: even with nothing new; a consumer that acks only every ACK_EVERY_SAMPLES samples
#: would otherwise never report a window smaller than that (a low IMU rate).
POKE_S = 0.003
#: Longest gap between two re-sent clocks while nothing answers [s].
POKE_MAX_S = 0.25
#: On an interrupt: wall seconds to let the consumers take what was released.
INTERRUPT_DRAIN_S = 3.0
#: Wall seconds a node gets to exit after SIGINT (then SIGTERM, then SIGKILL).
STOP_TIMEOUT_S = 5.0
#: The recorder gets longer: it drains and writes the index.
RECORDER_STOP_TIMEOUT_S = 20.0
#: Lines of a dead node's log shown.
LOG_TAIL_LINES = 12


# ---------------------------------------------------------------------------- nodes
@dataclass(frozen=True)
class NodeSpec:
    """A node of the graph.

    Attributes
    ----------
    role : str
        Short name used for log files and messages (``turntable``, ``imu``, ...).
    ack_name : str
        Its ``FlowAck.node`` (the ROS node name).
    package, executable, module : str
        Console script ``install/<package>/lib/<package>/<executable>``, or
        ``python -m <module>``.
    kind : str
        ``producer`` or ``consumer`` in the flow-control protocol.
    """

    role: str
    ack_name: str
    package: str
    executable: str
    module: str
    kind: str


TURNTABLE = NodeSpec("turntable", "turntable", "rins_turntable", "turntable_node",
                     "rins_turntable.node", "producer")
IMU = NodeSpec("imu", "imu_sim", "rins_imu_sim", "imu_sim_node", "rins_imu_sim.node",
               "producer")
INS = NodeSpec("ins", "ins", "rins_ins", "ins_node", "rins_ins.node", "consumer")
RECORDER = NodeSpec("recorder", "recorder", "rins_tools", "recorder", "rins_tools.recorder",
                    "consumer")


def node_command(spec: NodeSpec, args: Sequence[str] = ()) -> list[str]:
    """Command line starting ``spec``: the installed console script when there is one."""
    try:
        from ament_index_python.packages import get_package_prefix

        exe = Path(get_package_prefix(spec.package)) / "lib" / spec.package / spec.executable
        if exe.is_file() and os.access(exe, os.X_OK):
            return [str(exe), *args]
    except Exception:
        pass
    return [sys.executable, "-m", spec.module, *args]


def _die_with_parent() -> None:  # runs in the child between fork and exec
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG: SIGTERM when the parent dies
    except OSError:
        pass


def describe_exit(code: int | None) -> str:
    """``exit status 1`` / ``killed by SIGKILL`` / ``running``."""
    if code is None:
        return "running"
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit status {code}"


class Child:
    """A node process: own session/process group, output to a log file."""

    def __init__(self, spec: NodeSpec, cmd: Sequence[str], env: Mapping[str, str],
                 log_path: Path, cwd: str | None = None) -> None:
        self.spec = spec
        self.cmd = list(cmd)
        self.log_path = log_path
        self._log = open(log_path, "wb")
        self.proc = subprocess.Popen(
            self.cmd, stdin=subprocess.DEVNULL, stdout=self._log, stderr=subprocess.STDOUT,
            env=dict(env), cwd=cwd, start_new_session=True, preexec_fn=_die_with_parent)
        self.expected_exit = False

    @property
    def name(self) -> str:
        return self.spec.role

    def poll(self) -> int | None:
        return self.proc.poll()

    def send(self, sig: int) -> None:
        """Signal the child's whole process group."""
        if self.proc.poll() is not None:
            return
        try:
            os.killpg(self.proc.pid, sig)
        except (ProcessLookupError, PermissionError):
            pass

    def wait(self, timeout: float, abort: Callable[[], bool] = lambda: False) -> bool:
        """Wait up to ``timeout`` s for the exit; give up early when ``abort()``."""
        end = time.monotonic() + timeout
        while True:
            try:
                self.proc.wait(timeout=max(0.0, min(0.1, end - time.monotonic())))
                return True
            except subprocess.TimeoutExpired:
                if abort() or time.monotonic() >= end:
                    return False

    def stop(self, timeout: float = STOP_TIMEOUT_S, interrupted: bool = False,
             abort: Callable[[], bool] = lambda: False) -> int | None:
        """SIGINT (unless ``interrupted``: sent already), then SIGTERM, then SIGKILL;
        returns the exit code. One signal at a time: a second SIGINT would interrupt the
        node's own clean shutdown. ``abort()`` true (a second Ctrl-C): SIGKILL at once."""
        self.expected_exit = True
        steps = ((signal.SIGINT, timeout), (signal.SIGTERM, 2.0), (signal.SIGKILL, 2.0))
        for i, (sig, wait_s) in enumerate(steps):
            if self.proc.poll() is not None:
                break
            if abort():
                sig = signal.SIGKILL
            if not (i == 0 and interrupted) or sig == signal.SIGKILL:
                self.send(sig)
            if self.wait(wait_s, abort if sig != signal.SIGKILL else (lambda: False)):
                break
        # whatever the node may have left in its group goes too
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        self._log.close()
        return self.proc.poll()

    def tail(self, n: int = LOG_TAIL_LINES) -> list[str]:
        """Last ``n`` lines of the node's log."""
        try:
            self._log.flush()
            lines = self.log_path.read_text(errors="replace").splitlines()
        except OSError:
            return []
        return lines[-n:]


# ---------------------------------------------------------------------------- flow control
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


# ---------------------------------------------------------------------------- the run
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
    errors: list[tuple] = field(default_factory=list)  # live NavError rows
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
    """

    def __init__(self, *, children: Sequence[tuple[NodeSpec, list[str]]],
                 env: Mapping[str, str], log_dir: Path, flow: FlowControl, domain_id: int,
                 scenario_yaml: str, progress: Any = None,
                 where: Callable[[int], str] | None = None, player: Any = None,
                 expected_outputs: int = 0, cwd: str | None = None) -> None:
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
        self.children: list[Child] = []
        self.outcome = Outcome()
        #: RINS_TRACE_FLOW=1: every ack and clock step on stderr (diagnosing a graph).
        self._trace = os.environ.get("RINS_TRACE_FLOW", "") not in ("", "0")
        self._radial_nmi: float | None = None

    # -- helpers
    def _say(self, text: str) -> None:
        if self.progress is not None:
            self.progress.message(text)
        else:
            print(text, file=sys.stderr, flush=True)

    def _dead_child(self) -> Child | None:
        for c in self.children:
            if not c.expected_exit and c.poll() is not None:
                return c
        return None

    def _fail_child(self, c: Child) -> None:
        o = self.outcome
        o.status = "failed"
        o.failed_node = c.name
        o.reason = (f"node '{c.name}' ({c.spec.executable}) stopped unexpectedly "
                    f"({describe_exit(c.poll())}) at simulated t = "
                    f"{max(self.flow.clock_ns, 0) / NS:.3f} s")
        o.log_tail = c.tail()
        o.recorder_died = c.spec is RECORDER

    # -- main
    def run(self, signals: Signals) -> Outcome:
        """Start everything, run to the end (or interrupt/failure), stop everything."""
        t_start = time.monotonic()
        for spec, cmd in self.child_specs:
            self.children.append(Child(spec, cmd, self.env, self.log_dir / f"{spec.role}.log",
                                       cwd=self.cwd))
        try:
            import rclpy
            from rclpy.context import Context
            from rclpy.signals import SignalHandlerOptions
        except ImportError as exc:  # pragma: no cover  (./rins always has rclpy)
            self.outcome.status = "failed"
            self.outcome.reason = f"rclpy is not available ({exc})"
            self._stop_all()
            return self.outcome
        context = Context()
        rclpy.init(context=context, domain_id=self.domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
        node = None
        executor = None
        try:
            node, executor = self._make_node(context)
            if self._wait_ready(executor, signals, node):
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

        from rins_msgs.msg import FlowAck, NavError

        from .recorder import make_executor

        node = Node("rins_orchestrator", context=context)
        self._Clock = Clock
        self.clock_pub = node.create_publisher(Clock, T.CLOCK, B.CLOCK_QOS.to_rclpy())
        self.scenario_pub = node.create_publisher(String, T.SCENARIO, B.LATCHED_QOS.to_rclpy())
        self.scenario_pub.publish(String(data=self.scenario_yaml))
        node.create_subscription(FlowAck, T.FLOW_ACK, self._on_ack, B.ACK_QOS.to_rclpy())
        self.error_sub = node.create_subscription(NavError, T.INS_ERROR, self._on_error,
                                                  B.SAMPLE_QOS.to_rclpy())
        if self.player is not None:
            self.player.setup(node)
        executor = make_executor(context)
        executor.add_node(node)
        return node, executor

    def _on_ack(self, msg: Any) -> None:
        if self._trace:
            print(f"rins: flow: ack {msg.node} stamp {int(msg.stamp_ns)} count {int(msg.count)} "
                  f"(clock {self.flow.clock_ns})", file=sys.stderr, flush=True)
        self.flow.on_ack(msg.node, int(msg.stamp_ns), int(msg.count), time.monotonic())

    def _on_error(self, m: Any) -> None:
        t_ns = m.header.stamp.sec * NS + m.header.stamp.nanosec
        self.outcome.errors.append((t_ns, m.lat_error_m, m.lon_error_m, m.radial_error_m,
                                    m.status, m.imu_samples, m.gimbal_missing))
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

    def _wait_ready(self, executor: Any, signals: Signals, node: Any) -> bool:
        deadline = time.monotonic() + READY_TIMEOUT_S
        next_poll = 0.0
        while True:
            executor.spin_once(timeout_sec=0.05)
            now = time.monotonic()
            if signals.received:
                self.outcome.status = "interrupted"
                self.outcome.signal = signals.first
                return False
            if now >= next_poll:
                next_poll = now + POLL_S
                dead = self._dead_child()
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

    def _drive(self, executor: Any, signals: Signals) -> None:
        from rins_common.ros_params import freeze_heap

        flow = self.flow
        freeze_heap()
        now = time.monotonic()
        flow.start(now)
        self._publish_clock(0)
        flow.published(0, now)
        next_poll = now + POLL_S
        where = self.where
        while True:
            executor.spin_once(timeout_sec=flow.wake_in(time.monotonic()))
            now = time.monotonic()
            c = flow.next_clock(now)
            if c is not None:
                self._publish_clock(c)
                flow.published(c, now)
            if signals.received:
                self.outcome.status = "interrupted"
                self.outcome.signal = signals.first
                break
            if flow.done():
                break
            if now >= next_poll:
                next_poll = now + POLL_S
                dead = self._dead_child()
                if dead is not None:
                    self._fail_child(dead)
                    break
                if now - flow.last_progress_wall > STALL_TIMEOUT_S:
                    name, stamp = flow.slowest()
                    self.outcome.status = "failed"
                    self.outcome.reason = (
                        f"the graph stalled: no progress for {STALL_TIMEOUT_S:.0f} s; "
                        f"'{name}' acknowledged up to t = {max(stamp, 0) / NS:.3f} s, "
                        f"clock at {flow.clock_ns / NS:.3f} s")
                    break
                if self.progress is not None:
                    t = max(flow.clock_ns, 0)
                    self.progress.update(t / NS, (lambda: where(t)) if where else "",
                                         self._radial_nmi)
            if flow.should_poke(now):
                # consumers ack on each clock message: ask again
                self._publish_clock_again()
        self.outcome.wall_s = time.monotonic() - (flow.w0 or now)
        if self.outcome.status == "complete":
            # the last NavError messages are on their way: take them (bounded wait)
            deadline = time.monotonic() + 2.0
            while (len(self.outcome.errors) < self.expected_outputs
                   and time.monotonic() < deadline and not signals.received):
                executor.spin_once(timeout_sec=0.05)
        if self.progress is not None:
            t = max(flow.clock_ns, 0)
            self.progress.update(t / NS, (lambda: where(t)) if where else "", self._radial_nmi,
                                 force=True)
            self.progress.finish()

    def _finish(self, executor: Any, signals: Signals) -> None:
        """Interrupt drain, then stop the children in order."""
        flow = self.flow
        o = self.outcome
        if o.status == "interrupted" and executor is not None and flow.clock_ns >= 0:
            target = flow.released_last_imu_ns()
            deadline = time.monotonic() + INTERRUPT_DRAIN_S
            self._say(f"rins: {signal.Signals(o.signal).name}: stopping at simulated t = "
                      f"{flow.clock_ns / NS:.3f} s; letting the consumers take what was "
                      "released ...")
            while (not flow.caught_up(target) and time.monotonic() < deadline
                   and len(signals.received) < 2 and self._dead_child() is None):
                executor.spin_once(timeout_sec=0.05)
            t_end = time.monotonic() + 0.3
            while time.monotonic() < t_end and len(signals.received) < 2:
                executor.spin_once(timeout_sec=0.05)  # the last acks and errors
        o.clock_ns = max(flow.clock_ns, 0)
        o.acks = dict(flow.acked)
        o.released = flow.released_samples() if self.player is None else self.player.published
        if len(signals.received) >= 2:
            for c in self.children:
                c.expected_exit = True
                c.send(signal.SIGKILL)
        self._stop_all(lambda: len(signals.received) >= 2)

    def _stop_all(self, abort: Callable[[], bool] = lambda: False) -> None:
        order = ([c for c in self.children if c.spec.kind == "producer"]
                 + [c for c in self.children if c.spec.kind == "consumer"
                    and c.spec is not RECORDER]
                 + [c for c in self.children if c.spec is RECORDER])
        # the producers and the INS together (they are independent), the recorder last
        first = [c for c in order if c.spec is not RECORDER]
        for c in first:
            c.expected_exit = True
            c.send(signal.SIGINT)
        for c in first:
            c.stop(STOP_TIMEOUT_S, interrupted=True, abort=abort)
        for c in order:
            if c.spec is RECORDER:
                c.stop(RECORDER_STOP_TIMEOUT_S, abort=abort)


__all__ = ["NodeSpec", "TURNTABLE", "IMU", "INS", "RECORDER", "node_command", "Child",
           "FlowControl", "flow_window_ns", "Outcome", "Signals", "Graph", "describe_exit"]


# ---------------------------------------------------------------------------- sessions
def parse_speed(text: str | None, default: float | None = None) -> float | None:
    """``--speed``: a positive number (1 = real time) or ``max`` (None)."""
    from rins_common.errors import UserError

    if text is None:
        return default
    if str(text).strip().lower() == "max":
        return None
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value) or value <= 0:
        raise UserError(f"--speed: {text!r} is not allowed; expected a number > 0 "
                        "(1 = real time) or max")
    return value


def repo_root() -> Path:
    """Where ``bags/`` lives: $RINS_ROOT (set by ./rins), else the current directory."""
    return Path(os.environ.get("RINS_ROOT") or os.getcwd())


def default_bag_dir(name: str, root: Path | None = None) -> Path:
    """``bags/<scenario>-<UTC time>`` (a suffix -2, -3, ... if that exists already)."""
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    base = (root or repo_root()) / "bags" / f"{name}-{stamp}"
    path, n = base, 1
    while path.exists():
        n += 1
        path = base.with_name(f"{base.name}-{n}")
    return path


def resolve_bag_dir(arg: str | None, name: str) -> Path:
    """The bag directory of ``--bag DIR`` (must not exist) or the default one."""
    from rins_common.errors import UserError

    if arg is None:
        return default_bag_dir(name)
    p = Path(arg)
    if p.exists():
        raise UserError(f"--bag: {arg!r} already exists; choose a new directory "
                        "(a bag is never overwritten)")
    parent = p.absolute().parent
    while not parent.exists():
        parent = parent.parent
    if not os.access(parent, os.W_OK | os.X_OK):
        raise UserError(f"--bag: cannot create {arg!r}: {str(parent)!r} is not writable")
    return p


def pick_domain() -> tuple[int, Any, bool]:
    """``(domain_id, lock_handle, private)``: $ROS_DOMAIN_ID when set, else a free
    private domain reserved by a lock (keep the handle until the run ends)."""
    from rins_common.errors import UserError

    from .domain import acquire_domain

    env = os.environ.get("ROS_DOMAIN_ID", "").strip()
    if env:
        try:
            d = int(env)
        except ValueError:
            raise UserError(f"ROS_DOMAIN_ID: {env!r} is not allowed; expected an integer "
                            "0..232 (or unset it for a private domain)") from None
        if not 0 <= d <= 232:
            raise UserError(f"ROS_DOMAIN_ID: {env!r} is out of range; expected 0..232")
        return d, None, False
    d, handle = acquire_domain()
    return d, handle, True


@dataclass
class Session:
    """Everything one ``run`` or ``replay`` needs (built by the commands).

    Attributes
    ----------
    mode : str
        ``run`` or ``replay``.
    scenario : rins_tools.scenario.Scenario
        Resolved scenario (the INS and nodes' parameters; stored in the bag).
    end_ns : int
        Final clock [ns].
    last_imu_ns, n_imu : int
        Stamp of the last IMU sample and the number of IMU samples of the run.
    speed : float or None
        ``--speed`` (None = max).
    bag_dir : Path or None
        Bag to record (None: ``--no-record``).
    json_path : str or None
        ``--json`` target.
    roles : sequence of NodeSpec
        Node processes besides the recorder.
    player : object or None
        In-process producer (replay).
    """

    mode: str
    scenario: Any
    end_ns: int
    last_imu_ns: int
    n_imu: int
    speed: float | None
    bag_dir: Path | None
    json_path: str | None
    roles: Sequence[NodeSpec]
    player: Any = None
    report: bool = True


#: Topics the recorder waits to see a publisher on before it acks ready (run).
RUN_REQUIRED = (T.CLOCK, T.GIMBAL_STATE, T.GIMBAL_JOINTS, T.IMU_RAW, T.TRUTH_FIX,
                T.TRUTH_ODOM, T.INS_FIX, T.INS_ODOM, T.INS_IMU, T.INS_ERROR, T.DIAGNOSTICS)


def execute(s: Session) -> int:
    """Run a session to its end; print the summary; return the exit status
    (0 complete, 1 failed, 128 + signal when interrupted)."""
    import shutil
    import tempfile

    from rins_common.errors import UserError

    from . import params as P
    from .domain import domain_env, release_domain
    from .progress import Progress, gimbal_where
    from .summary import check_json_target

    check_json_target(s.json_path)
    scn = s.scenario
    work = Path(tempfile.mkdtemp(prefix=f"rins-{s.mode}-{scn.name}-"))
    keep_work = False
    domain_id, lock, private = pick_domain()
    try:
        log_dir = work / "logs"
        log_dir.mkdir()
        paths = P.write_params_files(scn.values, work)
        scenario_yaml = scn.to_yaml()
        (work / "scenario.yaml").write_text(scenario_yaml)
        children: list[tuple[NodeSpec, list[str]]] = []
        for spec in s.roles:
            key = "imu" if spec is IMU else spec.role
            children.append((spec, node_command(
                spec, ["--ros-args", "--params-file", str(paths[key])])))
        if s.bag_dir is not None:
            s.bag_dir.parent.mkdir(parents=True, exist_ok=True)
            required = RUN_REQUIRED if s.player is None else s.player.required_topics()
            rec_args = ["--bag", str(s.bag_dir), "--scenario-file", str(work / "scenario.yaml"),
                        "--custom", f"rins.mode={s.mode}", "--custom", f"rins.scenario={scn.name}"]
            for t in required:
                rec_args += ["--require", t]
            if s.speed is not None:
                rec_args += ["--nice", str(PACED_NICE)]
            children.append((RECORDER, node_command(RECORDER, rec_args)))
        consumers = [spec.ack_name for spec, _ in children if spec.kind == "consumer"]
        producers = {spec.ack_name: len(consumers) for spec, _ in children
                     if spec.kind == "producer"}
        rate = scn.imu.rate_hz
        flow = FlowControl(end_ns=s.end_ns, imu_rate_hz=rate, last_imu_ns=s.last_imu_ns,
                           window_ns=flow_window_ns(scn.ins.sync_timeout_s, rate),
                           speed=s.speed, producers=producers, consumers=consumers,
                           consumer_min={INS.ack_name: 1} if s.bag_dir is not None else None)
        if s.player is not None:
            s.player.consumers = len(consumers)
        where_fn = None
        try:
            where_fn = gimbal_where(scn.turntable.schedule())
        except Exception:
            where_fn = None
        progress = Progress(s.end_ns / NS)
        env = domain_env(domain_id)
        env.setdefault("PYTHONUNBUFFERED", "1")
        env.setdefault("RCUTILS_COLORIZED_OUTPUT", "0")
        speed_txt = "max" if s.speed is None else f"{s.speed:g}x"
        print(f"rins: {s.mode} {scn.name}: {s.end_ns / NS:g} s simulated, IMU {rate:g} Hz, "
              f"speed {speed_txt}, ROS domain {domain_id}"
              + (" (private; set ROS_DOMAIN_ID to choose one)" if private else " ($ROS_DOMAIN_ID)"),
              file=sys.stderr, flush=True)
        if s.bag_dir is not None:
            print(f"rins: recording to {s.bag_dir}", file=sys.stderr, flush=True)
        expected_outputs = sample_index(scn.ins.output_rate_hz, s.end_ns)
        graph = Graph(children=children, env=env, log_dir=log_dir, flow=flow,
                      domain_id=domain_id, scenario_yaml=scenario_yaml, progress=progress,
                      where=where_fn, player=s.player, expected_outputs=expected_outputs)
        with Signals() as signals:
            outcome = graph.run(signals)
        code = _conclude(s, outcome, work, log_dir)
        keep_work = code == 1 and s.bag_dir is None
        return code
    except UserError:
        raise
    finally:
        if lock is not None:
            release_domain(lock)
        if keep_work:
            print(f"rins: logs kept in {work / 'logs'}", file=sys.stderr)
        else:
            shutil.rmtree(work, ignore_errors=True)


def _conclude(s: Session, o: Outcome, work: Path, log_dir: Path) -> int:
    """After the graph: recover/close the bag, summary, report, logs, exit status."""
    import shutil

    from rins_common.errors import UserError

    from .summary import ErrorSeries, format_summary, summarize, write_json

    scn = s.scenario
    bag_ok = False
    if s.bag_dir is not None:
        if s.bag_dir.exists() and not (s.bag_dir / "metadata.yaml").exists() and \
                any(s.bag_dir.glob("*.mcap")):
            try:
                counts = B.recover(s.bag_dir)
                print(f"rins: the recorder did not close the bag; recovered "
                      f"{sum(counts.values())} messages up to the crash", file=sys.stderr)
            except Exception as exc:
                print(f"rins: cannot recover the bag {s.bag_dir}: {exc}", file=sys.stderr)
        bag_ok = (s.bag_dir / "metadata.yaml").exists()
        if s.bag_dir.exists():
            dest = s.bag_dir / "logs"
            dest.mkdir(exist_ok=True)
            for f in log_dir.glob("*.log"):
                shutil.copy2(f, dest / f.name)
            for f in work.glob("*.yaml"):
                shutil.copy2(f, dest / f.name)
    errors = ErrorSeries.from_rows(o.errors)
    fix = len(o.errors)
    bag_imu = None
    if bag_ok:
        try:
            with B.Bag(s.bag_dir) as bag:  # type: ignore[arg-type]
                errors = ErrorSeries.from_records(m for _t, _ns, m in bag.messages([T.INS_ERROR]))
                fix = bag.count(T.INS_FIX)
                bag_imu = bag.count(T.IMU_RAW)
        except UserError as exc:
            print(f"rins: the bag cannot be read back: {exc}", file=sys.stderr)
            bag_ok = False
            if o.status == "complete":
                o.status = "failed"
                o.reason = f"the bag {s.bag_dir} cannot be read back ({exc})"
    ins_count = o.acks.get(INS.ack_name, (-1, 0))[1]
    consumed = [c for _n, (_st, c) in o.acks.items()]
    if bag_imu is not None:
        consumed.append(bag_imu)
    lost = max(0, o.released - min(consumed)) if consumed else o.released
    gimbal_missing = int(errors.gimbal_missing[-1]) if len(errors) else 0
    summary = summarize(
        errors, scenario=scn.name, mode=s.mode, duration_s=o.clock_ns / NS,
        imu_rate_hz=scn.imu.rate_hz, wall_s=o.wall_s if o.wall_s > 0 else None,
        lost_samples=lost,
        samples={"imu": ins_count, "gimbal": max(0, ins_count - gimbal_missing), "fix": fix},
        extra={"complete": o.status == "complete" and o.clock_ns >= s.end_ns,
               "bag": str(s.bag_dir) if bag_ok else None})
    if bag_ok:
        write_json(summary, s.bag_dir / "summary.json")  # type: ignore[operator]
        if s.report:
            try:
                from .report import write_report
                files = write_report(s.bag_dir, s.bag_dir / "report")  # type: ignore[operator]
                print(f"rins: report: {len(files)} plots in {s.bag_dir / 'report'}",
                      file=sys.stderr)
            except Exception as exc:
                print(f"rins: report plots not written: {type(exc).__name__}: {exc}",
                      file=sys.stderr)
    if s.json_path:
        write_json(summary, s.json_path)
    # with --json - the JSON owns stdout; the human summary goes to stderr then
    print(format_summary(summary), flush=True,
          file=sys.stderr if s.json_path == "-" else sys.stdout)
    if o.status == "failed":
        msg = f"rins: error: {o.reason}"
        if o.log_tail:
            msg += f"\nrins: last lines of the {o.failed_node} log:\n" + "\n".join(
                "    " + line for line in o.log_tail)
        if bag_ok:
            msg += f"\nrins: the bag is readable up to the failure: {s.bag_dir}"
        print(msg, file=sys.stderr, flush=True)
        return 1
    if o.status == "interrupted":
        print(f"rins: interrupted by {signal.Signals(o.signal).name} at simulated t = "
              f"{o.clock_ns / NS:.3f} s" + (f"; bag closed: {s.bag_dir}" if bag_ok else ""),
              file=sys.stderr, flush=True)
        return 128 + int(o.signal)
    if lost:
        print(f"rins: warning: {lost} IMU samples were produced but not consumed",
              file=sys.stderr)
    return 0
