"""``./rins optimize`` figures: navgrade's deterministic error set, 72 h.

Prints the candidate evaluations per minute of the linear-model cost (target >= 1000 on
one core), the best sequence found within the time limit against yuan16 and
yuan16-improved (linear model), and with ``--sim`` the batch simulation of the three
over the 72 h (issue 16's target: the simulated peak at least 20 % below yuan16's).
Run after ``source install/setup.bash``:
``.venv/bin/python bench/bench_optimize.py [--time-limit 300] [--sim]``.
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from rins_analytic.optimize import schedule_of
from rins_tools.commands.optimize import _check, run
from rins_tools.scenario import load_scenario

ap = argparse.ArgumentParser()
ap.add_argument("--time-limit", type=float, default=300.0, help="search wall time [s]")
ap.add_argument("--steps", default="8-16")
ap.add_argument("--sim", action="store_true", help="also simulate the three over 72 h")
a = ap.parse_args()

from rins_analytic.optimize import parse_steps  # noqa: E402

sc = load_scenario("navgrade", [], "72h")
t0 = time.perf_counter()
res = run(sc, parse_steps(a.steps), a.time_limit)
st, best, refs = res["stats"], res["best"], res["refs"]
print(f"navgrade deterministic set, 72 h: {st['evaluations']} candidates in {st['wall_s']:.0f} s "
      f"= {st['per_minute']:.0f} evaluations/min (target >= 1000, one core)")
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
        print(f"  {name:<16} simulated peak radial {sim[name]:8.1f} m ({100 * (sim[name] / ys - 1):+.1f}"
              f" % vs yuan16; linear {sim['linear_' + name]:.1f} m)")
    print(f"  simulation: {time.perf_counter() - t1:.0f} s")
print(f"total {time.perf_counter() - t0:.0f} s")
