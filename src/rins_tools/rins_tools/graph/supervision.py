"""Process supervision of a graph run: the node processes, how they start and stop.

Every node is its own process, started from the installed console script
(``install/<pkg>/lib/<pkg>/<exe>``, else ``python -m <module>``) in its own session and
process group, with ``PR_SET_PDEATHSIG`` so that even a ``kill -9`` of the orchestrator
leaves no orphan; stdout and stderr go to ``<role>.log``. A stop is SIGINT, then SIGTERM,
then SIGKILL, one signal at a time; the producers and the INS stop together, the recorder
last (it drains and closes the bag).
"""
from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

#: Wall seconds a node gets to exit after SIGINT (then SIGTERM, then SIGKILL).
STOP_TIMEOUT_S = 5.0
#: The recorder gets longer: it drains and writes the index.
RECORDER_STOP_TIMEOUT_S = 20.0
#: Lines of a dead node's log shown.
LOG_TAIL_LINES = 12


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
        ``producer`` or ``consumer`` in the flow-control protocol, or ``viewer`` (outside
        it: the graph never waits for it).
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
INS = NodeSpec("ins", "ins", "rins_tools", "emulated_ins", "rins_tools.emulated_ins", "consumer")
RECORDER = NodeSpec("recorder", "recorder", "rins_tools", "recorder", "rins_tools.recorder",
                    "consumer")
FOXGLOVE = NodeSpec("foxglove", "foxglove_bridge", "rins_tools", "foxglove_bridge",
                    "rins_tools.foxglove_bridge", "viewer")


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


def start_children(specs: Sequence[tuple[NodeSpec, list[str]]], env: Mapping[str, str],
                   log_dir: Path, cwd: str | None = None) -> list[Child]:
    """Start every ``(spec, command)``; each logs to ``log_dir/<role>.log``."""
    return [Child(spec, cmd, env, log_dir / f"{spec.role}.log", cwd=cwd) for spec, cmd in specs]


def first_unexpected_exit(children: Sequence[Child]) -> Child | None:
    """The first child that exited without being asked to, or None."""
    for c in children:
        if not c.expected_exit and c.poll() is not None:
            return c
    return None


def stop_in_order(children: Sequence[Child], abort: Callable[[], bool] = lambda: False) -> None:
    """Stop every child: the producers and the INS together (they are independent), the
    recorder last. ``abort()`` true (a second signal): SIGKILL at once."""
    order = ([c for c in children if c.spec.kind == "producer"]
             + [c for c in children if c.spec.kind == "consumer" and c.spec is not RECORDER]
             + [c for c in children if c.spec.kind == "viewer"]
             + [c for c in children if c.spec is RECORDER])
    first = [c for c in order if c.spec is not RECORDER]
    for c in first:
        c.expected_exit = True
        c.send(signal.SIGINT)
    for c in first:
        c.stop(STOP_TIMEOUT_S, interrupted=True, abort=abort)
    for c in order:
        if c.spec is RECORDER:
            c.stop(RECORDER_STOP_TIMEOUT_S, abort=abort)


def kill_all(children: Sequence[Child]) -> None:
    """SIGKILL every child's process group at once (a second signal)."""
    for c in children:
        c.expected_exit = True
        c.send(signal.SIGKILL)


__all__ = ["NodeSpec", "TURNTABLE", "IMU", "INS", "RECORDER", "FOXGLOVE", "node_command", "describe_exit",
           "Child", "start_children", "first_unexpected_exit", "stop_in_order", "kill_all",
           "STOP_TIMEOUT_S", "RECORDER_STOP_TIMEOUT_S", "LOG_TAIL_LINES"]
