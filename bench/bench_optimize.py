"""``./rins optimize`` figures: navgrade's deterministic error set, 72 h.

Prints the candidate evaluations per minute of the linear-model cost (target >= 1000 on
one core), the best sequence found within the time limit (or the candidate budget)
against yuan16 and yuan16-improved (linear model), and with ``--sim`` the batch
simulation of the three over the 72 h (issue 16's target: the simulated peak at least
20 % below yuan16's). ``--workers K`` / ``--scheduler ADDRESS`` run the search on the
Dask engine, as the command does. Run after ``source install/setup.bash``:
``.venv/bin/python bench/bench_optimize.py [--time-limit 300] [--candidates N] [--workers 2] [--sim]``.
"""
from __future__ import annotations

import argparse
import math
import tempfile
import time
from contextlib import nullcontext
from pathlib import Path


def parse() -> argparse.Namespace:
    ap = argparse.ArgumentParser()
    ap.add_argument("--time-limit", type=float, default=None,
                    help="search wall time [s] (default 300, none with --candidates)")
    ap.add_argument("--candidates", type=int, default=None, help="candidate budget")
    ap.add_argument("--steps", default="8-16")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=None, help="embedded Dask cluster of K")
    ap.add_argument("--scheduler", default=None, help="an existing Dask scheduler")
    ap.add_argument("--sim", action="store_true", help="also simulate the three over 72 h")
    return ap.parse_args()


def main() -> None:
    from rins_analytic.optimize import parse_steps, schedule_of
    from rins_tools.commands.optimize import _check, dask_executor, run
    from rins_tools.scenario import load_scenario
    from rins_tools.study.engine import open_engine

    a = parse()
    limit = a.time_limit if a.time_limit is not None else (math.inf if a.candidates else 300.0)
    sc = load_scenario("navgrade", [], "72h")
    t0, c0 = time.perf_counter(), time.process_time()
    dask = a.workers is not None or a.scheduler
    with (open_engine(a.workers, a.scheduler) if dask else nullcontext()) as engine:
        res = run(sc, parse_steps(a.steps), limit, a.seed, a.candidates,
                  dask_executor(engine) if dask else None)
        where = (f"{engine.scheduler} ({engine.workers} workers)" if dask else "in process")
    cpu = time.process_time() - c0
    st, best, refs = res["stats"], res["best"], res["refs"]
    print(f"navgrade deterministic set, 72 h, {where}: {st['evaluations']} candidates "
          f"({st['tasks']} tasks, stopped by {st['stopped_by']}) in {st['wall_s']:.0f} s = "
          f"{st['per_minute']:.0f} evaluations/min (target >= 1000, one core)"
          + ("" if dask else f"; {cpu:.0f} CPU s = {60 * st['evaluations'] / cpu:.0f} per "
             "CPU minute"))
    y = refs["yuan16"].peak_m
    for name, v in [("optimized", best.peak_m)] + [(n, r.peak_m) for n, r in refs.items()]:
        print(f"  {name:<16} linear peak radial {v:8.1f} m  ({100 * (v / y - 1):+.1f} % vs yuan16)")
    print(f"  best: {len(best.moves)} steps, stop {best.stop_s} s, turn {best.turn_s} s: "
          + " ".join(f"{s.axis}{s.angle_deg:+g}" for s in res["schedule"].steps))
    if a.sim:
        with tempfile.TemporaryDirectory() as d:
            p = Path(d) / "best.yaml"
            p.write_text(schedule_of(best.moves, best.stop_s, best.turn_s).to_yaml())
            t1 = time.perf_counter()
            sim = _check(sc, res, str(p), 72 * 3600.0)
        ys = sim["yuan16"]
        for name in ("optimized", "yuan16", "yuan16-improved"):
            print(f"  {name:<16} simulated peak radial {sim[name]:8.1f} m "
                  f"({100 * (sim[name] / ys - 1):+.1f} % vs yuan16; linear "
                  f"{sim['linear_' + name]:.1f} m)")
        print(f"  simulation: {time.perf_counter() - t1:.0f} s")
    print(f"total {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
