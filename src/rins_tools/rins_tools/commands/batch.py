"""``./rins batch``: the scenario through the cores, no middleware (days in seconds)."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from rins_common.errors import UserError

from .. import summary as _summary
from ..bag_storage import DEFAULT_COMPRESSION, BagWriteError, check_compression
from ..batch import BatchEngine, ProgressBar, simulate
from ..scenario import load_scenario


def error_series(errors) -> _summary.ErrorSeries:
    """Summary columns from the batch engine's :class:`rins_ins.outputs.NavErrors`."""
    return _summary.ErrorSeries(
        t_ns=errors.t_ns, lat_error_m=errors.lat_error_m, lon_error_m=errors.lon_error_m,
        radial_error_m=errors.radial_error_m, status=errors.status.astype("int64"),
        imu_samples=errors.imu_samples.astype("int64"),
        gimbal_missing=errors.gimbal_missing.astype("int64"))


def _bag_writer(engine: BatchEngine, writer):
    """The ``on_chunk`` that writes a chunk into the bag, the alignment's result first (its
    stamp precedes the chunk's outputs) in the chunk where it ends."""
    written = False

    def on_chunk(chunk) -> None:
        nonlocal written
        if not written and engine.nav.alignment is not None:
            writer.write_alignment(engine.alignment_report())
            written = True
        writer.write_chunk(chunk)
    return on_chunk


def cmd_batch(args: argparse.Namespace) -> int:
    scenario = load_scenario(args.scenario, args.overrides, args.duration)
    compression = check_compression(getattr(args, "compression", DEFAULT_COMPRESSION))
    _summary.check_json_target(args.json)
    out = Path(args.out) if args.out else None
    if out is not None and out.exists():
        raise UserError(f"--out: {str(out)!r} already exists; choose a new directory "
                        "(a bag is never overwritten)")
    engine = BatchEngine(scenario)
    writer = None
    on_chunk = None
    if out is not None:
        from ..batch_bag import OutputBag
        writer = OutputBag(out, scenario, engine.imu.error_model_fields(), compression)
        on_chunk = _bag_writer(engine, writer)
    bar = ProgressBar(f"batch {scenario.name}")
    try:
        result = simulate(scenario, on_chunk=on_chunk, progress=bar, engine=engine)
    except BagWriteError as exc:
        bar.close()
        writer.close()                 # complete up to its last whole chunk
        t_s = max(writer.writer.last_good_end_ns, 0) / 1e9
        print(f"rins: error: {exc} at t={t_s:.1f} s (the bag is readable up to there)",
              file=sys.stderr)
        return 1
    finally:
        bar.close()
        if writer is not None:
            writer.close()
    extra = {"complete": True, **result.extra}
    if out is not None:
        extra["bag"] = str(out)
    s = _summary.summarize(
        error_series(result.errors), scenario=scenario.name, mode="batch",
        duration_s=scenario.duration_s, imu_rate_hz=scenario.imu.rate_hz,
        wall_s=result.wall_s, lost_samples=0,
        samples={"imu": result.imu_samples, "gimbal": result.gimbal_samples,
                 "fix": len(result.t_ns)}, extra=extra)
    print(_summary.format_summary(s))
    if out is not None:
        try:
            from ..report import write_report
        except ImportError:
            write_report = None
        if write_report is not None:
            write_report(out, out)
    if args.json:
        _summary.write_json(s, args.json)
    sys.stdout.flush()
    return 0
