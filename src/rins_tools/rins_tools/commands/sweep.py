"""``./rins sweep``: a grid of scenario keys, ``--runs N`` Monte Carlo runs per point.

``--vary KEY=V1,V2,...`` takes any scenario key, each value parsed as YAML (a list value
in brackets: ``--vary imu.gyro.bias_deg_h=[0.01,0,0],[0,0.01,0]``; the values are split
at top-level commas only); several ``--vary`` make a grid, the first key varying
slowest. Every point runs the same N seeds (run ``i``'s ``imu.seed`` derived from
``--seed`` and ``i``), so points differ only by their keys. An unknown KEY is bad input
(exit 2, before anything runs); an invalid value makes that point's runs fail with the
reason, and the other points go on. The summary is the ``montecarlo`` summary of each
point, with its ``set`` values, in a list ``points``; the plots show the final radial
error against each varied key. Details: docs/montecarlo.md.
"""
from __future__ import annotations

import argparse

from .montecarlo import add_study_options, execute


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``./rins sweep`` (the scenario options are added by the CLI)."""
    parser.add_argument("--vary", metavar="KEY=V1,V2,...", action="append", required=True,
                        default=[],
                        help="a scenario key and its values, each parsed as YAML (a list in "
                             "brackets); repeat for a grid")
    add_study_options(parser, runs_required=False)


def cmd_sweep(args: argparse.Namespace) -> int:
    """Entry point of ``./rins sweep`` (see the module doc)."""
    from ..study import build_definition

    definition = build_definition("sweep", args.scenario, args.overrides or [], args.duration,
                                  args.vary, args.runs, args.seed)
    return execute(definition, args, "sweep")[1]


__all__ = ["add_arguments", "cmd_sweep"]
