"""Sessions: one ``./rins run`` or ``./rins replay`` from its inputs to its exit status.

:func:`execute` reserves the ROS domain (``$ROS_DOMAIN_ID`` when set, so external tools
can join, else a free private one: :func:`rins_common.domain.acquire_domain`; always with
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``), writes each node's parameters file
(:mod:`rins_tools.params`) and the resolved scenario into a work directory, builds the
children and the flow control, runs the :class:`~.runtime.Graph`, and hands the
:class:`~.runtime.Outcome` to :func:`rins_tools.graph.conclusion.conclude` (bag, summary,
report, exit status). The helpers the commands need before that (``--speed``, ``--bag``)
are here too.
"""
from __future__ import annotations

import math
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from rins_common import topics as T
from rins_common.domain import acquire_domain, domain_env, release_domain
from rins_common.errors import UserError
from rins_common.options import RuntimeOptions
from rins_common.timing import sample_index
from rins_common.units import NS

from ..recorder import PACED_NICE
from .flow import FlowControl, flow_window_ns
from .runtime import Graph, Signals
from .supervision import FOXGLOVE, IMU, INS, RECORDER, NodeSpec, node_command

#: Topics the recorder waits to see a publisher on before it acks ready (run).
RUN_REQUIRED = (T.CLOCK, T.GIMBAL_STATE, T.GIMBAL_JOINTS, T.IMU_RAW, T.TRUTH_FIX,
                T.TRUTH_ODOM, T.INS_FIX, T.INS_ODOM, T.INS_IMU, T.INS_ERROR, T.INS_ALIGNMENT,
                T.DIAGNOSTICS)


# ---------------------------------------------------------------------------- inputs
def parse_speed(text: str | None, default: float | None = None) -> float | None:
    """``--speed``: a positive number (1 = real time) or ``max`` (None)."""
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


def repo_root(options: RuntimeOptions) -> Path:
    """Where ``bags/`` lives: ``$RINS_ROOT`` (set by ./rins), else the current directory."""
    return options.root_or(os.getcwd())


def default_bag_dir(name: str, root: Path) -> Path:
    """``root/bags/<scenario>-<UTC time>`` (a suffix -2, -3, ... if that exists already)."""
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    base = root / "bags" / f"{name}-{stamp}"
    path, n = base, 1
    while path.exists():
        n += 1
        path = base.with_name(f"{base.name}-{n}")
    return path


def resolve_bag_dir(arg: str | None, name: str, root: Path) -> Path:
    """The bag directory of ``--bag DIR`` (must not exist) or the default one under
    ``root`` (:func:`repo_root`)."""
    if arg is None:
        return default_bag_dir(name, root)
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


def pick_domain(options: RuntimeOptions) -> tuple[int, IO[str] | None, bool]:
    """``(domain_id, lock_handle, private)``: ``$ROS_DOMAIN_ID`` when set, else a free
    private domain reserved by a lock (keep the handle until the run ends)."""
    if options.domain_id is not None:
        return options.domain_id, None, False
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
    report : bool
        Write the report plots into the bag.
    compression : str
        MCAP chunk compression of the bag (``zstd``, ``lz4``, ``none``).
    foxglove : tuple of (str, int) or None
        Serve the run's topics to Foxglove on ``(host, port)`` (``--foxglove``).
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
    compression: str = "zstd"
    foxglove: tuple[str, int] | None = None


# ---------------------------------------------------------------------------- the run
def execute(s: Session, options: RuntimeOptions) -> int:
    """Run a session to its end; print the summary; return the exit status
    (0 complete, 1 failed, 128 + signal when interrupted)."""
    from ..summary import check_json_target

    check_json_target(s.json_path)
    work = Path(tempfile.mkdtemp(prefix=f"rins-{s.mode}-{s.scenario.name}-"))
    keep_work = False
    domain_id, lock, private = pick_domain(options)
    try:
        code = _run(s, options, work, domain_id, private)
        keep_work = code == 1 and s.bag_dir is None
        return code
    finally:
        if lock is not None:
            release_domain(lock)
        if keep_work:
            print(f"rins: logs kept in {work / 'logs'}", file=sys.stderr)
        else:
            shutil.rmtree(work, ignore_errors=True)


def _run(s: Session, options: RuntimeOptions, work: Path, domain_id: int,
         private: bool) -> int:
    """The steps of :func:`execute` inside its work directory."""
    from ..progress import Progress
    from .conclusion import conclude

    scn = s.scenario
    log_dir = work / "logs"
    log_dir.mkdir()
    scenario_yaml = scn.to_yaml()
    children = _children(s, work, scenario_yaml)
    flow = _flow_control(s, children)
    if s.player is not None:
        s.player.consumers = len(flow.consumers)
    progress = Progress(s.end_ns / NS)
    _announce(s, domain_id, private)
    graph = Graph(children=children, env=_child_env(domain_id), log_dir=log_dir, flow=flow,
                  domain_id=domain_id, scenario_yaml=scenario_yaml, progress=progress,
                  where=_gimbal_where(scn), player=s.player,
                  expected_outputs=sample_index(scn.ins.output_rate_hz, s.end_ns),
                  executor=options.executor, trace_flow=options.trace_flow)
    with Signals() as signals:
        outcome = graph.run(signals)
    return conclude(s, outcome, work, log_dir)


def _children(s: Session, work: Path, scenario_yaml: str) -> list[tuple[NodeSpec, list[str]]]:
    """The node commands, each with its parameters file, and the recorder's (when
    recording); writes the parameters files and ``scenario.yaml`` into ``work``."""
    from .. import params as P

    paths = P.write_params_files(s.scenario.values, work)
    (work / "scenario.yaml").write_text(scenario_yaml)
    children: list[tuple[NodeSpec, list[str]]] = []
    for spec in s.roles:
        key = "imu" if spec is IMU else spec.role
        children.append((spec, node_command(
            spec, ["--ros-args", "--params-file", str(paths[key])])))
    if s.bag_dir is not None:
        s.bag_dir.parent.mkdir(parents=True, exist_ok=True)
        children.append((RECORDER, node_command(RECORDER, _recorder_args(s, work))))
    if s.foxglove is not None:
        host, port = s.foxglove
        children.append((FOXGLOVE, node_command(FOXGLOVE, ["--host", host, "--port", str(port)])))
    return children


def _recorder_args(s: Session, work: Path) -> list[str]:
    required = RUN_REQUIRED if s.player is None else s.player.required_topics()
    args = ["--bag", str(s.bag_dir), "--scenario-file", str(work / "scenario.yaml"),
            "--custom", f"rins.mode={s.mode}", "--custom", f"rins.scenario={s.scenario.name}",
            "--compression", s.compression]
    for t in required:
        args += ["--require", t]
    if s.speed is not None:
        args += ["--nice", str(PACED_NICE)]
    return args


def _flow_control(s: Session, children: Sequence[tuple[NodeSpec, list[str]]]) -> FlowControl:
    """The flow control of these children: every consumer, every producer waiting for
    all of them; with a recorder, the INS is ready once its outputs are matched."""
    consumers = [spec.ack_name for spec, _ in children if spec.kind == "consumer"]
    producers = {spec.ack_name: len(consumers) for spec, _ in children
                 if spec.kind == "producer"}
    scn = s.scenario
    rate = scn.imu.rate_hz
    return FlowControl(end_ns=s.end_ns, imu_rate_hz=rate, last_imu_ns=s.last_imu_ns,
                       window_ns=flow_window_ns(scn.ins.sync_timeout_s, rate),
                       speed=s.speed, producers=producers, consumers=consumers,
                       consumer_min={INS.ack_name: 1} if s.bag_dir is not None else None)


def _gimbal_where(scn: Any) -> Any:
    """The progress line's gimbal text, or None when the schedule cannot give it."""
    from ..progress import gimbal_where

    try:
        return gimbal_where(scn.turntable.schedule())
    except Exception:
        return None


def _child_env(domain_id: int) -> dict[str, str]:
    env = domain_env(domain_id)
    env.setdefault("PYTHONUNBUFFERED", "1")
    env.setdefault("RCUTILS_COLORIZED_OUTPUT", "0")
    return env


def _announce(s: Session, domain_id: int, private: bool) -> None:
    """The set-up line (and where the bag goes) on stderr."""
    scn = s.scenario
    speed_txt = "max" if s.speed is None else f"{s.speed:g}x"
    print(f"rins: {s.mode} {scn.name}: {s.end_ns / NS:g} s simulated, IMU {scn.imu.rate_hz:g} Hz, "
          f"speed {speed_txt}, ROS domain {domain_id}"
          + (" (private; set ROS_DOMAIN_ID to choose one)" if private else " ($ROS_DOMAIN_ID)"),
          file=sys.stderr, flush=True)
    if s.bag_dir is not None:
        print(f"rins: recording to {s.bag_dir}", file=sys.stderr, flush=True)
    if s.foxglove is not None:
        print(f"rins: live view for Foxglove on ws://{s.foxglove[0]}:{s.foxglove[1]} "
              "(Open connection -> Foxglove WebSocket; layout: docs/foxglove-layout.json)",
              file=sys.stderr, flush=True)


__all__ = ["Session", "execute", "parse_speed", "repo_root", "default_bag_dir",
           "resolve_bag_dir", "pick_domain", "RUN_REQUIRED"]
