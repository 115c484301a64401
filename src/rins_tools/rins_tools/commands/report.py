"""``./rins report BAG [--out DIR] [--json FILE]``: the summary and plots of a bag."""
from __future__ import annotations

import argparse
import sys


def cmd_report(args: argparse.Namespace) -> int:
    from ..report import report
    from ..summary import check_json_target, format_summary, write_json

    check_json_target(getattr(args, "json", None))
    summary, files, wall_s = report(args.bag, args.out)
    if getattr(args, "json", None):
        write_json(summary, args.json)
    stream = sys.stderr if getattr(args, "json", None) == "-" else sys.stdout
    print(format_summary(summary), file=stream)
    out = files[0].parent if files else args.out
    print(f"report: {len(files)} plots in {out} ({wall_s:.1f} s)", file=stream)
    for f in files:
        print(f"  {f}", file=stream)
    return 0
