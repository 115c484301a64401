"""After a graph run: the bag closed (or recovered), the summary, the report, the exit status.

:func:`conclude` takes a :class:`~.session.Session` and the :class:`~.runtime.Outcome` of
its graph. The summary comes from the bag when there is a readable one (what was
recorded), else from the orchestrator's own ``/rins/ins/error`` subscription
(``--no-record``). ``lost_samples`` is counted: the IMU samples the clock released minus
the fewest any consumer (INS, recorder, the bag's IMU count) consumed.
"""
from __future__ import annotations

import shutil
import signal
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rins_common import topics as T
from rins_common.errors import UserError
from rins_common.units import NS

from .. import bag as B
from ..summary import ErrorSeries, format_summary, summarize, write_json
from .runtime import Outcome
from .supervision import INS

if TYPE_CHECKING:
    from .session import Session


def conclude(s: Session, o: Outcome, work: Path, log_dir: Path) -> int:
    """Recover/close the bag, summary, report, logs; return the exit status
    (0 complete, 1 failed, 128 + signal when interrupted)."""
    bag_ok = close_bag(s.bag_dir, work, log_dir) if s.bag_dir is not None else False
    errors, fix, bag_imu = ErrorSeries.from_nav_rows(o.errors), len(o.errors), None
    if bag_ok:
        try:
            errors, fix, bag_imu = read_back(s.bag_dir)  # type: ignore[arg-type]
        except UserError as exc:
            print(f"rins: the bag cannot be read back: {exc}", file=sys.stderr)
            bag_ok = False
            if o.status == "complete":
                o.status = "failed"
                o.reason = f"the bag {s.bag_dir} cannot be read back ({exc})"
    lost = lost_samples(o, bag_imu)
    summary = _summary(s, o, errors, fix, lost, bag_ok)
    if bag_ok:
        _write_into_bag(s, summary)
    if s.json_path:
        write_json(summary, s.json_path)
    # with --json - the JSON owns stdout; the human summary goes to stderr then
    print(format_summary(summary), flush=True,
          file=sys.stderr if s.json_path == "-" else sys.stdout)
    return exit_status(s, o, lost, bag_ok)


def close_bag(bag_dir: Path, work: Path, log_dir: Path) -> bool:
    """Recover the bag when the recorder could not close it, copy the logs, parameters
    files and scenario into ``bag_dir/logs``; whether the bag has its ``metadata.yaml``."""
    if bag_dir.exists() and not (bag_dir / "metadata.yaml").exists() and \
            any(bag_dir.glob("*.mcap")):
        try:
            counts = B.recover(bag_dir)
            print(f"rins: the recorder did not close the bag; recovered "
                  f"{sum(counts.values())} messages up to the crash", file=sys.stderr)
        except Exception as exc:
            print(f"rins: cannot recover the bag {bag_dir}: {exc}", file=sys.stderr)
    bag_ok = (bag_dir / "metadata.yaml").exists()
    if bag_dir.exists():
        try:
            dest = bag_dir / "logs"
            dest.mkdir(exist_ok=True)
            for f in [*log_dir.glob("*.log"), *work.glob("*.yaml")]:
                shutil.copy2(f, dest / f.name)
        except OSError as exc:          # e.g. the disk the bag filled: the bag still counts
            print(f"rins: the logs were not copied into {bag_dir} ({exc.strerror or exc})",
                  file=sys.stderr)
    return bag_ok


def read_back(bag_dir: Path) -> tuple[ErrorSeries, int, int]:
    """``(NavError records, INS fixes, IMU samples)`` as recorded (UserError: unreadable)."""
    with B.Bag(bag_dir) as bag:
        errors = ErrorSeries.from_records(m for _t, _ns, m in bag.messages([T.INS_ERROR]))
        return errors, bag.count(T.INS_FIX), bag.count(T.IMU_RAW)


def lost_samples(o: Outcome, bag_imu: int | None) -> int:
    """IMU samples released but not consumed by every consumer (and the bag)."""
    consumed = [c for _n, (_st, c) in o.acks.items()]
    if bag_imu is not None:
        consumed.append(bag_imu)
    return max(0, o.released - min(consumed)) if consumed else o.released


def _summary(s: Session, o: Outcome, errors: ErrorSeries, fix: int, lost: int,
             bag_ok: bool) -> dict[str, Any]:
    ins_count = o.acks.get(INS.ack_name, (-1, 0))[1]
    gimbal_missing = int(errors.gimbal_missing[-1]) if len(errors) else 0
    scn = s.scenario
    return summarize(
        errors, scenario=scn.name, mode=s.mode, duration_s=o.clock_ns / NS,
        imu_rate_hz=scn.imu.rate_hz, wall_s=o.wall_s if o.wall_s > 0 else None,
        lost_samples=lost,
        samples={"imu": ins_count, "gimbal": max(0, ins_count - gimbal_missing), "fix": fix},
        extra={"complete": o.status == "complete" and o.clock_ns >= s.end_ns,
               "bag": str(s.bag_dir) if bag_ok else None,
               **({"alignment": o.alignment} if o.alignment is not None else {})})


def _write_into_bag(s: Session, summary: dict[str, Any]) -> None:
    """``summary.json`` and (unless switched off) the report plots into the bag."""
    bag_dir: Path = s.bag_dir  # type: ignore[assignment]
    try:
        write_json(summary, bag_dir / "summary.json")
    except UserError as exc:                # the disk the bag filled, say
        print(f"rins: summary.json not written into the bag: {exc}", file=sys.stderr)
        return
    if not s.report:
        return
    try:
        from ..report import write_report
        files = write_report(bag_dir, bag_dir / "report")
        print(f"rins: report: {len(files)} plots in {bag_dir / 'report'}", file=sys.stderr)
    except Exception as exc:
        print(f"rins: report plots not written: {type(exc).__name__}: {exc}", file=sys.stderr)


def exit_status(s: Session, o: Outcome, lost: int, bag_ok: bool) -> int:
    """Print how the run ended (failure, interruption, lost samples); its exit status."""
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


__all__ = ["conclude", "close_bag", "read_back", "lost_samples", "exit_status"]
