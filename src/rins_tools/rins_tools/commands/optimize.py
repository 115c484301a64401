"""``./rins optimize``: search rotation sequences for the least peak radial error of the
scenario's deterministic error set (linear model; :mod:`rins_analytic.optimize`).

Writes to ``--out`` (default ``bags/optimize-<scenario>-<UTC time>/``) ``best.yaml`` (a
schedule file ``turntable.sequence`` accepts), ``optimize.md`` (the comparison with
yuan16 and yuan16-improved) and with ``--json FILE`` the summary. ``--sim-duration`` adds
the batch simulation of the three (deterministic error set, noise off).
"""
from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from rins_common.config import parse_duration
from rins_common.errors import UserError
from rins_common.units import HOUR

#: Stop times searched [s] (with the scenario's own).
STOPS_S: tuple[int, ...] = (5, 10, 20, 30, 60)
#: Turn times searched, as multiples of the shortest the gimbal's rate limit allows.
TURN_FACTORS: tuple[float, ...] = (1.0, 2.0)
COMPARE: tuple[str, ...] = ("yuan16", "yuan16-improved")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``./rins optimize`` (the scenario options are added by the CLI)."""
    parser.add_argument("--steps", metavar="N|LO-HI", default=None,
                        help="steps per cycle, even (default 4-16)")
    parser.add_argument("--time-limit", metavar="DUR", default="2min",
                        help="wall time of the search: 90s, 30min (default 2min)")
    parser.add_argument("--sim-duration", metavar="DUR", default="0",
                        help="also simulate the best, yuan16 and yuan16-improved over DUR "
                             "(batch engine, deterministic errors; default 0 = off)")
    parser.add_argument("--seed", metavar="S", type=int, default=0, help="search seed")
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


def run(scenario, steps, time_limit_s: float, seed: int = 0) -> dict:
    """Search and compare; the summary's content (and the best schedule)."""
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
                         start=list(refs.values()))
    sched = schedule_of(best.moves, best.stop_s, best.turn_s, "optimized")
    return {"best": best, "schedule": sched, "refs": refs, "stats": stats,
            "space": {"steps": list(steps), "stops_s": stops, "turns_s": turns}}


def _simulate(scenario, sequence: str, duration_s: float) -> float:
    """Peak radial error [m] of the batch engine with the error set the search minimises
    (:func:`rins_analytic.optimize.deterministic_set`: no noise, temperature, lever arm)."""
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
    data = dict(scenario.values, duration_s=duration_s, turntable=tt, imu=imu)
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
            "wall_s": res["stats"]["wall_s"]}


def markdown(s: dict) -> str:
    """The comparison table of the summary ``s`` as markdown."""
    lin = s["linear_peak_radial_m"]
    y = lin["yuan16"]
    lines = [f"optimize {s['scenario']}: {s['evaluations']} candidates in {s['wall_s']:.0f} s "
             f"({s['evaluations_per_minute']:.0f}/min), {s['duration_s'] / HOUR:g} h, "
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


def cmd_optimize(args: argparse.Namespace) -> int:
    """Entry point of ``./rins optimize``."""
    from rins_analytic.optimize import parse_steps

    from ..scenario import load_scenario
    from ..summary import check_json_target
    from .montecarlo import default_out_dir

    steps = parse_steps(args.steps)
    limit = parse_duration(args.time_limit, "--time-limit")
    sim_s = 0.0 if str(args.sim_duration) in ("0", "0s") else parse_duration(
        args.sim_duration, "--sim-duration")
    check_json_target(args.json)
    scenario = load_scenario(args.scenario, args.overrides, args.duration)
    out = Path(args.out) if args.out else default_out_dir("optimize", scenario.name)
    if out.exists():
        raise UserError(f"--out: {str(out)!r} exists; allowed: a directory that does not exist")
    res = run(scenario, steps, limit, args.seed)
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
