"""The ``./rins`` command line: argument parsing and dispatch to the subcommands.

Every subcommand ``NAME`` is implemented by ``cmd_NAME(args) -> int`` in the module
``rins_tools.commands.NAME``, imported only when that subcommand runs. The exit status
is the contract's: 0 success, 2 bad input (:class:`rins_common.errors.UserError`, printed
as one line without a traceback), 1 a failure while running.

What a ``cmd_<name>(args)`` receives (``argparse.Namespace``):

* scenario options (run, batch, analyze): ``args.scenario`` (str | None),
  ``args.duration`` (str | None, unparsed), ``args.overrides`` (list of "KEY=VALUE");
* run: ``args.speed`` (str | None: a number or "max"), ``args.bag``, ``args.no_record``,
  ``args.compression``, ``args.foxglove`` (str | None, unparsed), ``args.json``;
  batch: ``args.json``, ``args.out``, ``args.compression``;
* replay: ``args.bag`` (the input BAG), ``args.speed``, ``args.overrides``,
  ``args.out_bag`` (its ``--bag DIR``), ``args.compression``, ``args.json``;
* analyze: ``args.out``;  report: ``args.bag``, ``args.out``, ``args.json``;
* montecarlo: ``args.runs``, ``args.seed`` (int | None), ``args.workers`` (int | None),
  ``args.scheduler``, ``args.out``, ``args.resume``, ``args.json``; sweep: the same plus
  ``args.vary`` (list of str); budget: ``args.target``, ``args.confidence``, ``args.terms``,
  ``args.out``, ``args.json``; optimize: ``args.steps``, ``args.time_limit`` (str | None),
  ``args.candidates`` (int | None), ``args.sim_duration``, ``args.seed``, ``args.workers``
  (int | None), ``args.scheduler``, ``args.out``, ``args.json``;
* every command: ``args.command``, ``args.extra`` (unknown options; only ``test`` gets any)
  and ``args.options``, the :class:`rins_common.options.RuntimeOptions` that :func:`main`
  read from the environment once (a bad value is exit 2 before the command runs).
"""
from __future__ import annotations

import argparse
import importlib
import importlib.util
import os
import sys
from collections.abc import Callable, Sequence

from rins_common.errors import UserError
from rins_common.options import from_environ

PROG = "rins"

EPILOG = ("Exit status: 0 success, 2 bad input (the message names the key, value and what "
          "is allowed), 1 a failure while running.")

#: What ``add_subparsers`` returns (the subcommands are added to it).
_Subparsers = argparse._SubParsersAction

DURATION_HELP = ("simulated duration: 90s, 30min, 2h, 14d or plain seconds "
                 "(default: the scenario's duration_s)")


def _add_scenario_options(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("scenario options")
    group.add_argument("--scenario", metavar="NAME|FILE.yaml", default=None,
                       help="built-in scenario name (see './rins scenarios') or a YAML file "
                            "(default: the default scenario)")
    group.add_argument("--duration", metavar="DUR", default=None, help=DURATION_HELP)
    group.add_argument("--set", metavar="KEY=VALUE", action="append", default=[],
                       dest="overrides",
                       help="override a dotted scenario key, VALUE parsed as YAML, e.g. "
                            "--set imu.gyro.bias_deg_h=[0.01,0,0] (repeatable)")


def _add_speed(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--speed", metavar="X|max", default=None,
                        help="pace simulated time at X times real time, or 'max' to run as "
                             "fast as the slowest node allows, losing nothing")


def _add_json(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", metavar="FILE", default=None,
                        help="also write the summary as JSON to FILE")


def _add_compression(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--compression", metavar="zstd|lz4|none", default="zstd",
                        help="MCAP chunk compression of the bag (default zstd: about 10x smaller "
                             "than none; every MCAP reader decompresses it)")


def build_parser() -> argparse.ArgumentParser:
    """The complete argument parser (also used by the tests and the README)."""
    parser = argparse.ArgumentParser(
        prog=PROG,
        description="rins: a dual-axis rotational INS emulated as a ROS 2 Jazzy node suite. "
                    "Sets itself up on first use (virtual environment, wheels, colcon build).",
        epilog=EPILOG)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for add in (_add_run, _add_batch, _add_replay, _add_analyze, _add_report, _add_montecarlo,
                _add_sweep, _add_schemes, _add_budget, _add_optimize, _add_scenarios, _add_test):
        add(sub)
    return parser


def _add_run(sub: _Subparsers) -> None:
    p = sub.add_parser("run", help="run a scenario through the ROS node graph, record a bag",
                       description="Start every node as its own process on one ROS domain "
                                   "($ROS_DOMAIN_ID if set, else a free private one), drive "
                                   "simulated time, record every topic to an MCAP bag under "
                                   "bags/, and print a summary.", epilog=EPILOG)
    _add_scenario_options(p)
    _add_speed(p)
    p.add_argument("--bag", metavar="DIR", default=None,
                   help="bag directory to write (must not exist; default: bags/<scenario>-<time>)")
    p.add_argument("--no-record", action="store_true", help="do not record a bag")
    _add_compression(p)
    p.add_argument("--foxglove", metavar="[HOST:]PORT", default=None,
                   help="serve the run's topics live over the Foxglove WebSocket protocol on "
                        "HOST:PORT (default host 127.0.0.1; 0.0.0.0 for every interface)")
    _add_json(p)


def _add_batch(sub: _Subparsers) -> None:
    p = sub.add_parser("batch", help="run a scenario with the same core code, no middleware",
                       description="Run the scenario in one process without ROS, for long runs "
                                   "and studies; the same numbers as 'run' to float rounding.",
                       epilog=EPILOG)
    _add_scenario_options(p)
    _add_json(p)
    p.add_argument("--out", metavar="DIR", default=None, help="write plots and data to DIR")
    _add_compression(p)


def _add_replay(sub: _Subparsers) -> None:
    p = sub.add_parser("replay", help="feed a recorded bag into a fresh INS node",
                       description="Feed a bag's IMU, gimbal (and truth) topics into a fresh "
                                   "INS node, optionally with changed INS settings.",
                       epilog=EPILOG)
    p.add_argument("bag", metavar="BAG", help="bag directory recorded by 'run'")
    _add_speed(p)
    p.add_argument("--set", metavar="ins.KEY=VALUE", action="append", default=[],
                   dest="overrides", help="override an INS key, VALUE parsed as YAML (repeatable)")
    p.add_argument("--bag", metavar="DIR", default=None, dest="out_bag",
                   help="record the replay to this bag directory (must not exist)")
    _add_compression(p)
    _add_json(p)


def _add_analyze(sub: _Subparsers) -> None:
    p = sub.add_parser("analyze", help="compare the analytic error model with the simulation",
                       description="Evaluate the analytic error model (the paper's equations "
                                   "and the linear error model) beside the simulation and "
                                   "write the comparison plots.", epilog=EPILOG)
    _add_scenario_options(p)
    p.add_argument("--out", metavar="DIR", default=None, help="directory for the plots")


def _add_report(sub: _Subparsers) -> None:
    p = sub.add_parser("report", help="turn a bag into plots and the summary",
                       description="Read a bag recorded by 'run' or 'replay' and write plots "
                                   "and the same summary.", epilog=EPILOG)
    p.add_argument("bag", metavar="BAG", help="bag directory")
    p.add_argument("--out", metavar="DIR", default=None, help="directory for the plots")
    _add_json(p)


def _add_montecarlo(sub: _Subparsers) -> None:
    from .commands import montecarlo  # light module: argparse, os, rins_common.errors only
    p = sub.add_parser("montecarlo", help="N runs with independent seeds on Dask: statistics "
                       "beside the INS's own covariance",
                       description="Run the scenario N times through the batch engine, run i "
                                   "with imu.seed derived from --seed and i, on an embedded "
                                   "local Dask cluster (--workers K) or an existing one "
                                   "(--scheduler ADDRESS); stream the results to --out DIR as "
                                   "Parquet; print radial percentiles and north/east 1-sigma "
                                   "at checkpoints beside the INS covariance "
                                   "(docs/montecarlo.md).", epilog=EPILOG)
    _add_scenario_options(p)
    montecarlo.add_arguments(p)


def _add_sweep(sub: _Subparsers) -> None:
    from .commands import sweep
    p = sub.add_parser("sweep", help="a grid of scenario keys (--vary), N Monte Carlo runs per "
                       "point", description="Run --runs N Monte Carlo runs at every point of the "
                       "grid of --vary KEY=V1,V2,... (values parsed as YAML, lists in brackets; "
                       "several --vary make a grid) on Dask; the summary has one montecarlo "
                       "summary per point (docs/montecarlo.md).", epilog=EPILOG)
    _add_scenario_options(p)
    sweep.add_arguments(p)


def _add_schemes(sub: _Subparsers) -> None:
    from .commands.schemes import add_arguments
    p = sub.add_parser("schemes", help="peak error per unit error term for each rotation sequence",
                       description="Linear-model table of the peak radial and latitude error per "
                                   "unit error term and rotation sequence, with a simulation "
                                   "check of sample cells (docs/design-tools.md).", epilog=EPILOG)
    add_arguments(p)


def _add_budget(sub: _Subparsers) -> None:
    from .commands.budget import add_arguments
    p = sub.add_parser("budget", help="error budget of the scenario's error set against a "
                       "radial-error target, and allocations that meet it",
                       description="Every term of the scenario's error set (deterministic by the "
                                   "linear model, random by the covariance tracker) ranked by its "
                                   "radial error, the total at --confidence, the sensitivities, "
                                   "and equal-share and proportional allocations written as "
                                   "scenario YAML (docs/design-tools.md).", epilog=EPILOG)
    _add_scenario_options(p)
    add_arguments(p)


def _add_optimize(sub: _Subparsers) -> None:
    from .commands.optimize import add_arguments
    p = sub.add_parser("optimize", help="search rotation sequences for the least peak radial "
                       "error of the scenario's deterministic errors",
                       description="Search closed stop-then-turn sequences of 180 deg joint moves "
                                   "(steps, axes, senses, order, stop and turn times within the "
                                   "gimbal's rate limit) with the linear model as the cost; write "
                                   "the best as a schedule YAML and compare it with yuan16 and "
                                   "yuan16-improved (docs/design-tools.md).", epilog=EPILOG)
    _add_scenario_options(p)
    add_arguments(p)


def _add_scenarios(sub: _Subparsers) -> None:
    sub.add_parser("scenarios", help="list the built-in scenarios, one line each",
                   description="List the built-in scenarios with one line each.", epilog=EPILOG)


def _add_test(sub: _Subparsers) -> None:
    sub.add_parser("test", help="run the whole test suite (pytest)",
                   description="Run the unit tests of every package and the end-to-end "
                               "tests in tests/ with pytest and the repository's pytest.ini. "
                               "Arguments not known here are passed to pytest "
                               "(e.g. -k NAME, -x, -m slow, --co).", epilog=EPILOG)


def _subparser(parser: argparse.ArgumentParser, command: str) -> argparse.ArgumentParser:
    for action in parser._actions:  # argparse keeps the subparsers only here
        if isinstance(action, argparse._SubParsersAction):
            return action.choices.get(command, parser)
    return parser


def _resolve(command: str) -> Callable[[argparse.Namespace], int] | None:
    """Return ``cmd_<command>`` of ``rins_tools.commands.<command>``, or None when that
    module does not exist yet. Errors inside an existing module propagate."""
    module_name = f"rins_tools.commands.{command}"
    if importlib.util.find_spec(module_name) is None:
        return None
    module = importlib.import_module(module_name)
    func = getattr(module, f"cmd_{command}", None)
    if func is None:
        raise AttributeError(f"{module_name} defines no cmd_{command}(args)")
    return func


def _attach_negative_values(parser: argparse.ArgumentParser, argv: list[str]) -> list[str]:
    """``--duration -5s`` as ``--duration=-5s``: argparse takes a value that starts with
    ``-`` for an option and answers "expected one argument", which names neither the value
    nor what is allowed; attached, the value reaches the option's own check, whose error
    does. Only for options that take a value, and never for ``test`` (pytest's options)."""
    if not argv or argv[0] == "test":
        return argv
    sub = _subparser(parser, argv[0])
    takes_value = {o for a in sub._actions if a.option_strings and a.nargs != 0
                   for o in a.option_strings}
    out: list[str] = []
    i = 0
    while i < len(argv):
        tok = argv[i]
        nxt = argv[i + 1] if i + 1 < len(argv) else ""
        if tok in takes_value and len(nxt) > 1 and nxt[0] == "-" and (nxt[1].isdigit()
                                                                      or nxt[1] == "."):
            out.append(f"{tok}={nxt}")
            i += 2
            continue
        out.append(tok)
        i += 1
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``./rins`` (and the ``rins`` console script)."""
    parser = build_parser()
    argv = _attach_negative_values(parser, list(sys.argv[1:] if argv is None else argv))
    args, extra = parser.parse_known_args(argv)
    if extra and args.command != "test":  # only `test` passes unknown options on (to pytest)
        _subparser(parser, args.command).error(f"unrecognized arguments: {' '.join(extra)}")
    args.extra = extra
    func = _resolve(args.command)
    if func is None:
        print(f"{PROG}: '{args.command}' is not implemented yet", file=sys.stderr)
        return 1
    try:
        args.options = from_environ(os.environ)  # the environment, read once
        return int(func(args) or 0)
    except UserError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:               # writing an output failed (a full disk, ...)
        from .bag_storage import BagWriteError

        what = exc if isinstance(exc, BagWriteError) else (
            f"{exc.filename}: {(exc.strerror or str(exc)).lower()}" if exc.filename else exc)
        print(f"{PROG}: error: {what}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
