"""``./rins montecarlo``: N runs of a scenario with independent seeds, on Dask.

Run ``i`` is the batch engine on the scenario with ``imu.seed`` derived from ``--seed``
and ``i`` (:mod:`rins_tools.study.seeds`); runs execute on an embedded local cluster of
``--workers K`` processes, or on an existing cluster (``--scheduler ADDRESS``). Results
stream to ``--out DIR`` (default ``bags/montecarlo-<scenario>-<UTC time>/``) as Parquet
files, one per finished run; ``--resume`` continues an interrupted study there. The
summary (CONTRACT.md, "Summary JSON of montecarlo") is printed, written to
``DIR/summary.json`` and, with ``--json FILE``, to FILE. Details: docs/montecarlo.md.

Exit status: 0 when every run succeeded; 1 when a run failed (each is listed with its
reason; the others went on) or the cluster could not be used; 2 bad input.
"""
from __future__ import annotations

import argparse
import datetime as _dt
import os
import sys
from pathlib import Path
from typing import Any

from rins_common.errors import UserError


def _int_at_least(lo: int, what: str):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not allowed; expected {what}") from None
        if value < lo:
            raise argparse.ArgumentTypeError(f"{text!r} is not allowed; expected {what}")
        return value
    return parse


def add_study_options(parser: argparse.ArgumentParser, runs_required: bool) -> None:
    """The options ``montecarlo`` and ``sweep`` share (not the scenario options)."""
    parser.add_argument("--runs", metavar="N", required=runs_required, default=1,
                        type=_int_at_least(1, "an integer >= 1"),
                        help="Monte Carlo runs" + ("" if runs_required else
                                                   " per grid point (default 1)"))
    parser.add_argument("--seed", metavar="S", default=None,
                        type=_int_at_least(0, "an integer in 0..2**63-1"),
                        help="study seed: run i uses imu.seed derived from S and i "
                             "(default: the scenario's imu.seed)")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--workers", metavar="K", default=None,
                       type=_int_at_least(1, "an integer >= 1"),
                       help="worker processes of the embedded local Dask cluster "
                            "(default: the machine's cores)")
    where.add_argument("--scheduler", metavar="ADDRESS", default=None,
                       help="address of an existing Dask scheduler, e.g. tcp://HOST:8786 "
                            "(started with 'dask scheduler'; workers with 'dask worker ADDRESS')")
    parser.add_argument("--out", metavar="DIR", default=None,
                        help="directory for the results (Parquet), summary.json and plots "
                             "(must be new unless --resume; default bags/<command>-<scenario>-<time>)")
    parser.add_argument("--resume", action="store_true",
                        help="continue the study in --out DIR: finished runs are not run again "
                             "(refused when the study's definition differs)")
    parser.add_argument("--json", metavar="FILE", default=None,
                        help="also write the summary as JSON to FILE")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``./rins montecarlo`` (the scenario options are added by the CLI)."""
    add_study_options(parser, runs_required=True)


def default_out_dir(command: str, scenario_name: str) -> Path:
    """``bags/<command>-<scenario>-<UTC time>/`` under ``$RINS_ROOT`` (or the working
    directory)."""
    root = Path(os.environ.get("RINS_ROOT", "."))
    stamp = _dt.datetime.now(_dt.UTC).strftime("%Y%m%dT%H%M%SZ")
    safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in scenario_name)
    return root / "bags" / f"{command}-{safe}-{stamp}"


def out_dir(args: argparse.Namespace, command: str, scenario_name: str) -> Path:
    """``--out`` checked against ``--resume``."""
    if args.resume and not args.out:
        raise UserError("--resume: needs --out DIR, the directory of the study to continue")
    return Path(args.out) if args.out else default_out_dir(command, scenario_name)


def execute(definition, args: argparse.Namespace, command: str) -> tuple[dict[str, Any], int]:
    """Run the study of ``definition`` as the command line asks; ``(summary, status)``."""
    from ..study import StudyError, run_study
    from ..summary import check_json_target, write_json

    check_json_target(args.json)
    out = out_dir(args, command, definition.scenario_name)
    try:
        outcome = run_study(definition, workers=args.workers, scheduler=args.scheduler,
                            out=out, resume=args.resume)
    except StudyError as exc:
        print(f"rins: {command} failed: {exc}", file=sys.stderr)
        return {}, 1
    summary = outcome.summary
    if args.json:
        write_json(summary, args.json)
    stream = sys.stderr if args.json == "-" else sys.stdout
    print(format_study(summary), file=stream)
    print(f"  results: {out} (runs/, series/, covariance/, summary.json"
          + "".join(f", {p.name}" for p in outcome.plots) + ")", file=stream)
    stream.flush()
    if summary["runs_failed"]:
        print(f"rins: {summary['runs_failed']} run(s) failed (reasons in the summary's "
              "'failures' and in runs/)", file=sys.stderr)
        return summary, 1
    return summary, 0


def format_study(s: dict[str, Any]) -> str:
    """The summary as a few human lines (montecarlo or sweep)."""
    from ..study.stats import format_point

    eng = s["engine"]
    head = (f"{s['mode']} {s['scenario']}: {s['runs']} run(s)"
            + (" per point" if s["mode"] == "sweep" else "")
            + f" of {s['duration_s']:.0f} s, {s['runs_failed']} failed, on {eng['scheduler']} "
            f"({eng['workers']} workers) in {s['wall_s']:.1f} s wall")
    if s["mode"] != "sweep":
        return head + "\n" + format_point(s)
    lines = [head]
    for p in s["points"]:
        lines.append("point " + ", ".join(f"{k}={v}" for k, v in p["set"].items()) + ":")
        lines.append(format_point(p))
    return "\n".join(lines)


def cmd_montecarlo(args: argparse.Namespace) -> int:
    """Entry point of ``./rins montecarlo`` (see the module doc)."""
    from ..study import build_definition

    definition = build_definition("montecarlo", args.scenario, args.overrides or [],
                                  args.duration, [], args.runs, args.seed)
    return execute(definition, args, "montecarlo")[1]


__all__ = ["add_arguments", "add_study_options", "cmd_montecarlo", "execute", "format_study",
           "default_out_dir"]
