"""``./rins optimize``: search rotation sequences for the least peak radial error of the
scenario's deterministic error set (linear model; :mod:`rins_analytic.optimize`).

Writes to ``--out`` (default ``bags/optimize-<scenario>-<UTC time>/``) ``best.yaml`` (a
schedule file ``turntable.sequence`` accepts), ``optimize.md`` (the comparison with
yuan16 and yuan16-improved) and with ``--json FILE`` the summary. ``--sim-duration`` adds
the batch simulation of the three (deterministic error set, noise off).

The search's tasks (:class:`rins_analytic.optimize.Visit`, 256 candidates each) run in
this process, or with ``--workers K`` / ``--scheduler ADDRESS`` on the Monte Carlo
engine's Dask cluster (:func:`rins_tools.study.engine.open_engine`): the same tasks with
the same seeds, so with ``--candidates N`` the best does not depend on where they ran.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import uuid
from pathlib import Path
from typing import Any

from rins_common.config import parse_duration
from rins_common.errors import UserError
from rins_common.units import HOUR

from .montecarlo import _int_at_least

#: Stop times searched [s] (with the scenario's own).
STOPS_S: tuple[int, ...] = (5, 10, 20, 30, 60)
#: Turn times searched, as multiples of the shortest the gimbal's rate limit allows.
TURN_FACTORS: tuple[float, ...] = (1.0, 2.0)
COMPARE: tuple[str, ...] = ("yuan16", "yuan16-improved")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``./rins optimize`` (the scenario options are added by the CLI)."""
    parser.add_argument("--steps", metavar="N|LO-HI", default=None,
                        help="steps per cycle, even (default 4-16)")
    parser.add_argument("--time-limit", metavar="DUR", default=None,
                        help="wall time of the search: 90s, 30min (default 2min, or none "
                             "with --candidates)")
    parser.add_argument("--candidates", metavar="N", default=None,
                        type=_int_at_least(1, "an integer >= 1"),
                        help="candidate budget, in whole tasks of 256: the same --seed and N "
                             "give the same best with any --workers (default: until "
                             "--time-limit)")
    parser.add_argument("--sim-duration", metavar="DUR", default="0",
                        help="also simulate the best, yuan16 and yuan16-improved over DUR "
                             "(batch engine, deterministic errors; default 0 = off)")
    parser.add_argument("--seed", metavar="S", type=_int_at_least(0, "an integer >= 0"),
                        default=0, help="search seed (default 0)")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--workers", metavar="K", default=None,
                       type=_int_at_least(1, "an integer >= 1"),
                       help="run the search on an embedded local Dask cluster of K worker "
                            "processes (default: in this process)")
    where.add_argument("--scheduler", metavar="ADDRESS", default=None,
                       help="run the search on an existing Dask scheduler, e.g. "
                            "tcp://HOST:8786 (workers started with 'dask worker ADDRESS')")
    parser.add_argument("--out", metavar="DIR", default=None,
                        help="output directory (must not exist; default bags/optimize-<time>)")
    parser.add_argument("--json", metavar="FILE", default=None,
                        help="also write the summary as JSON to FILE")


def _space(scenario) -> tuple[list[int], list[int]]:
    """Stop and turn times [s] within the gimbal's limits (turntable.rate_deg_s is the
    largest rate; turns are whole seconds at constant rate)."""
    rate = float(scenario.turntable.rate_deg_s)
    t_min = math.ceil(180.0 / rate - 1e-9)
    stops = sorted(set(STOPS_S) | {int(round(scenario.turntable.stop_s))})
    return stops, sorted({int(math.ceil(f * t_min)) for f in TURN_FACTORS})


def _reference(cost, name: str, stop_s: int, turn_s: int):
    """A built-in sequence as a search candidate at the searched stop and turn times."""
    from rins_analytic.optimize import Best, moves_of
    from rins_kinematics.schedule import builtin

    mv = moves_of(builtin(name))
    return Best(mv, stop_s, turn_s, float(cost.peaks(mv[None], stop_s, turn_s)[0]))


#: ``engine`` of the summary when the search runs in this process.
IN_PROCESS: dict[str, Any] = {"scheduler": "in-process", "workers": 1}


def visit_task(cost, visit, parent):
    """One search task on a Dask worker: :func:`rins_analytic.optimize.run_visit` after
    the Monte Carlo tasks' allocator set-up (:func:`rins_tools.study.task.tune_allocator`:
    the cost's temporaries are a few MB each, as the batch engine's)."""
    from rins_analytic.optimize import run_visit

    from ..study.task import tune_allocator

    tune_allocator()
    return run_visit(cost, visit, parent)


def dask_executor(engine):
    """An :data:`rins_analytic.optimize.Executor` on ``engine``'s cluster
    (:class:`rins_tools.study.engine.Engine`).

    The cost model is scattered to every worker once; each task is submitted with its
    cell's previous task (a future) as its parent, so Dask runs a cell's tasks in order
    and different cells in parallel. At most ``2 x workers`` tasks are in flight, so the
    time limit overshoots by about one task.
    """
    def execute(cost, visits, best_of, stop) -> int:
        from distributed import as_completed

        from ..study import StudyError
        from ..study.engine import RETRIES

        client, token = engine.client, uuid.uuid4().hex[:8]
        [cost_f] = client.scatter([cost], broadcast=True, hash=False)
        latest: dict[int, Any] = dict(best_of)
        running = as_completed(loop=client.loop)
        window, done = 2 * max(1, engine.workers), 0
        try:
            for v in visits:
                while running.count() >= window:
                    next(running)
                if done and stop():
                    break
                fut = client.submit(visit_task, cost_f, v, latest.get(v.cell_index),
                                    key=f"rins-optimize-{token}-{v.index:06d}", retries=RETRIES)
                latest[v.cell_index] = fut
                running.add(fut)
                done += 1
            cells = sorted(latest)
            results = client.gather([latest[i] for i in cells])
        except Exception as exc:  # a task failed (lost workers, an error on a worker)
            client.cancel([f for f in latest.values() if hasattr(f, "cancel")])
            raise StudyError(f"a search task failed ({type(exc).__name__}: {exc})") from None
        best_of.update(zip(cells, results))
        return done
    return execute


def run(scenario, steps, time_limit_s: float, seed: int = 0, candidates: int | None = None,
        executor=None) -> dict:
    """Search and compare; the summary's content (and the best schedule).

    ``executor``: where the search's tasks run (default in this process, see
    :func:`dask_executor`); ``candidates``: the budget of :func:`rins_analytic.optimize.search`.
    """
    from rins_analytic.optimize import CostModel, deterministic_set, schedule_of, search

    if scenario.vehicle.moving:
        raise UserError(f"--scenario: vehicle.motion {scenario.vehicle.motion!r} is not "
                        "allowed with optimize; allowed: a moored scenario (static vehicle)")
    stops, turns = _space(scenario)
    cost = CostModel(scenario.site, deterministic_set(scenario.imu), float(scenario.duration_s),
                     scenario.ins.vertical)
    s0, t0 = int(round(scenario.turntable.stop_s)), turns[0]
    refs = {n: _reference(cost, n, s0, t0) for n in COMPARE}
    best, stats = search(cost, steps, stops, turns, time_limit_s, seed,
                         start=list(refs.values()), candidates=candidates, executor=executor)
    sched = schedule_of(best.moves, best.stop_s, best.turn_s, "optimized")
    return {"best": best, "schedule": sched, "refs": refs, "stats": stats,
            "space": {"steps": list(steps), "stops_s": stops, "turns_s": turns},
            "search": {"seed": seed, "candidates": candidates,
                       "time_limit_s": None if math.isinf(time_limit_s) else time_limit_s}}


def _simulate(scenario, sequence: str, duration_s: float) -> float:
    """Peak radial error [m] of the batch engine with the error set the search minimises
    (:func:`rins_analytic.optimize.deterministic_set`: no noise, temperature, lever arm),
    the INS started from the truth (``ins.alignment: truth``), as the linear model is."""
    import dataclasses

    import numpy as np

    from rins_analytic.optimize import deterministic_set

    from ..batch import simulate
    from ..scenario import from_dict

    tt = dict(scenario.values["turntable"], sequence=sequence)
    if sequence.endswith(".yaml"):
        for k in ("rate_deg_s", "stop_s", "accel_deg_s2"):
            tt.pop(k, None)
    ds = deterministic_set(scenario.imu)
    imu = dict(scenario.values["imu"], lever_arm_m=[0.0, 0.0, 0.0],
               gyro={k: v for k, v in dataclasses.asdict(ds.gyro).items()
                     if k in scenario.values["imu"]["gyro"]},
               accel={k: v for k, v in dataclasses.asdict(ds.accel).items()
                      if k in scenario.values["imu"]["accel"]})
    ins = dict(scenario.values.get("ins", {}))
    if "alignment" in ins:          # a self-alignment's attitude errors are not in the set
        ins["alignment"] = "truth"
    data = dict(scenario.values, duration_s=duration_s, turntable=tt, imu=imu, ins=ins)
    return float(np.max(simulate(from_dict("optimize-sim", data)).errors.radial_error_m))


def _check(scenario, res: dict, best_yaml: str, sim_s: float) -> dict:
    """Simulated peaks [m] over ``sim_s`` of the best and the references, and the linear
    model's over the same span (``linear_<name>``)."""
    from rins_analytic.optimize import CostModel, deterministic_set

    cost = CostModel(scenario.site, deterministic_set(scenario.imu), sim_s, scenario.ins.vertical)
    cands = {"optimized": (res["best"], best_yaml), **{n: (r, n) for n, r in res["refs"].items()}}
    out = {}
    for name, (b, seq) in cands.items():
        out[name] = _simulate(scenario, seq, sim_s)
        out[f"linear_{name}"] = float(cost.peaks(b.moves[None], b.stop_s, b.turn_s)[0])
    return out


def summary(scenario, res: dict, sim: dict) -> dict:
    """The summary JSON of ``optimize`` (documented in docs/design-tools.md)."""
    b = res["best"]
    return {"mode": "optimize", "scenario": scenario.name,
            "duration_s": float(scenario.duration_s), "space": res["space"],
            "best": {"steps": len(b.moves), "stop_s": b.stop_s, "turn_s": b.turn_s,
                     "peak_radial_m": b.peak_m,
                     "axes": [s.axis for s in res["schedule"].steps],
                     "angles_deg": [s.angle_deg for s in res["schedule"].steps]},
            "linear_peak_radial_m": {"optimized": b.peak_m,
                                     **{n: r.peak_m for n, r in res["refs"].items()}},
            "sim": sim, "evaluations": res["stats"]["evaluations"],
            "evaluations_per_minute": res["stats"]["per_minute"],
            "search": {k: res["search"][k] for k in ("seed", "candidates", "time_limit_s")}
            | {k: res["stats"][k] for k in ("tasks", "candidates_per_task", "cells",
                                            "stopped_by")},
            "engine": res.get("engine", IN_PROCESS), "wall_s": res["stats"]["wall_s"]}


def markdown(s: dict) -> str:
    """The comparison table of the summary ``s`` as markdown."""
    lin = s["linear_peak_radial_m"]
    y = lin["yuan16"]
    lines = [f"optimize {s['scenario']}: {s['evaluations']} candidates in {s['wall_s']:.0f} s "
             f"({s['evaluations_per_minute']:.0f}/min) on {s['engine']['scheduler']} "
             f"({s['engine']['workers']} worker(s)), {s['duration_s'] / HOUR:g} h, "
             "deterministic error set", "",
             "| sequence | linear peak radial [m] | vs yuan16 | simulated peak [m] "
             "(linear, same span) |", "|---|---:|---:|---:|"]
    for n, v in lin.items():
        sim = s["sim"].get(n)
        lines.append(f"| {n} | {v:.4g} | {100 * (v / y - 1):+.1f} % | "
                     + (f"{sim:.4g} ({s['sim'][f'linear_{n}']:.4g})" if sim is not None
                        else "") + " |")
    b = s["best"]
    lines += ["", f"best: {b['steps']} steps, stop {b['stop_s']} s, turn {b['turn_s']} s: "
              + " ".join(f"{a}{g:+g}" for a, g in zip(b["axes"], b["angles_deg"]))]
    return "\n".join(lines) + "\n"


def _time_limit(args: argparse.Namespace) -> float:
    """``--time-limit`` [s] (inf: none): without ``--candidates`` 2 min by default, with a
    budget none unless given."""
    if args.time_limit is not None:
        return parse_duration(args.time_limit, "--time-limit")
    return math.inf if args.candidates else 120.0


def _search(scenario, args: argparse.Namespace, steps, limit: float) -> dict:
    """:func:`run` in this process, or on Dask with ``--workers`` / ``--scheduler``."""
    if args.workers is None and not args.scheduler:
        return run(scenario, steps, limit, args.seed, args.candidates)
    from ..study.engine import open_engine

    with open_engine(args.workers, args.scheduler) as engine:
        res = run(scenario, steps, limit, args.seed, args.candidates, dask_executor(engine))
        res["engine"] = engine.describe()
    return res


def cmd_optimize(args: argparse.Namespace) -> int:
    """Entry point of ``./rins optimize``."""
    from rins_analytic.optimize import parse_steps

    from ..scenario import load_scenario
    from ..study.engine import StudyError, normalize_address
    from ..summary import check_json_target
    from .montecarlo import default_out_dir

    steps = parse_steps(args.steps)
    limit = _time_limit(args)
    if args.scheduler is not None:
        normalize_address(args.scheduler)
    sim_s = 0.0 if str(args.sim_duration) in ("0", "0s") else parse_duration(
        args.sim_duration, "--sim-duration")
    check_json_target(args.json)
    scenario = load_scenario(args.scenario, args.overrides, args.duration)
    out = Path(args.out) if args.out else default_out_dir("optimize", scenario.name)
    if out.exists():
        raise UserError(f"--out: {str(out)!r} exists; allowed: a directory that does not exist")
    try:
        res = _search(scenario, args, steps, limit)
    except StudyError as exc:
        print(f"rins: optimize failed: {exc}", file=sys.stderr)
        return 1
    out.mkdir(parents=True)
    best_yaml = out / "best.yaml"
    best_yaml.write_text(res["schedule"].to_yaml())
    sim = _check(scenario, res, str(best_yaml.resolve()), sim_s) if sim_s else {}
    s = summary(scenario, res, sim)
    (out / "optimize.md").write_text(markdown(s))
    print(markdown(s), end="")
    if args.json:
        Path(args.json).write_text(json.dumps(s, indent=1))
    print(f"wrote {best_yaml}, {out / 'optimize.md'}" + (f", {args.json}" if args.json else ""))
    return 0
