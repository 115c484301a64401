#!/usr/bin/env python3
"""The budget's allocation checked by Monte Carlo at 72 h (issue 16).

1. ``./rins budget --scenario navgrade --target 1nmi --duration 72h`` (its library call,
   :mod:`rins_tools.commands.budget`): the tables and the allocation YAMLs, written to
   ``--out`` (default a temporary directory);
2. ``./rins montecarlo`` of one allocation YAML (the study engine, embedded Dask cluster
   of ``--workers``): ``--runs`` runs over ``--mc-duration`` (default: the budget's);
3. the Monte Carlo P-quantile (``--confidence``, default 0.95) of the radial error at each
   checkpoint and at every sample time of the series, against the target, and the count
   of runs beyond the target at the end against the 99.9 % binomial bound for
   P(outside) = 1 - P.

The budget's bound holds at every time up to its duration, so a shorter
``--mc-duration`` checks the same allocation over a shorter span; with fewer runs or a
shorter span than 100 x 72 h the cost of the full size is extrapolated from the CPU
seconds of the runs (printed as such). Run after ``source install/setup.bash``::

    .venv/bin/python bench/bench_budget.py [--runs 100] [--mc-duration 72h] [--workers 2]
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import scipy.stats

FULL_RUNS, FULL_S = 100, 72 * 3600.0


def parse() -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="navgrade")
    ap.add_argument("--target", default="1nmi")
    ap.add_argument("--duration", default="72h", help="the budget's duration")
    ap.add_argument("--confidence", default="0.95")
    ap.add_argument("--mode", default="proportional", choices=("proportional", "equal"),
                    help="which allocation YAML the Monte Carlo runs")
    ap.add_argument("--runs", type=int, default=FULL_RUNS)
    ap.add_argument("--mc-duration", default=None, help="Monte Carlo span (default --duration)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", default=None, help="directory for the budget's outputs (new)")
    return ap.parse_args()


def run_budget(a: argparse.Namespace, out: Path) -> dict:
    """The budget and its files in ``out``; its summary."""
    from rins_tools.commands import budget
    from rins_tools.scenario import load_scenario

    target, p = budget.parse_distance(a.target), budget._probability(a.confidence)
    sc = load_scenario(a.scenario, [], a.duration)
    res = budget.compute(sc, float(sc.duration_s), target, p)
    s = budget.summary(sc, float(sc.duration_s), target, p, res)
    budget.write_outputs(out, sc, s, res)
    return s


def run_mc(a: argparse.Namespace, yaml_path: Path, study_out: Path):
    """The Monte Carlo of the allocation YAML; (summary, t_s, radial (R, T))."""
    from rins_tools.study import build_definition, run_study
    from rins_tools.study.runner import radial_matrix

    d = build_definition("montecarlo", str(yaml_path), [], a.mc_duration, [], a.runs, a.seed)
    outcome = run_study(d, workers=a.workers, out=study_out)
    t_s, radial = radial_matrix(d, outcome.collected, 0)
    cpu = [r.cpu_s for r in outcome.collected.ok.values()]
    return outcome.summary, t_s, radial, cpu


def report(a, s_budget: dict, mc: dict, t_s, radial, cpu: list[float], wall_s: float) -> None:
    p, target = s_budget["confidence"], s_budget["target_m"]
    al = s_budget["allocations"][a.mode]
    print(f"budget {s_budget['scenario']} {s_budget['duration_s'] / 3600:g} h, target "
          f"{target:.1f} m at P = {p:g}: today's total peak {s_budget['total_m']['peak']:.1f} m "
          f"(meets: {s_budget['meets_target']}); {a.mode} allocation bound "
          f"{al['bound_peak_m']:.1f} m ({s_budget['wall_s']:.0f} s)")
    n, dur = mc["runs"] - mc["runs_failed"], mc["duration_s"]
    print(f"montecarlo of allocation-{a.mode}.yaml: {n} runs of {dur / 3600:g} h "
          f"({mc['runs_failed']} failed) on {mc['engine']['workers']} workers in {wall_s:.0f} s")
    print("  checkpoint [h]  p50 [m]  p95 [m]  max [m]  P-quantile [m]  vs target")
    q_cp = [float(np.quantile(radial[:, np.argmin(abs(t_s - c))], p)) for c in mc["checkpoints_s"]]
    for c, p50, p95, mx, q in zip(mc["checkpoints_s"], mc["radial_error_m"]["p50"],
                                  mc["radial_error_m"]["p95"], mc["radial_error_m"]["max"], q_cp):
        print(f"  {c / 3600:14g} {p50:8.1f} {p95:8.1f} {mx:8.1f} {q:15.1f}  "
              f"{100 * q / target:5.1f} %")
    q_t = np.quantile(radial, p, axis=0)
    k = int(np.argmax(q_t))
    beyond = int(np.sum(radial[:, -1] > target))
    allowed = int(scipy.stats.binom.ppf(0.999, n, 1 - p))
    print(f"  worst P-quantile over the {len(t_s)} sample times: {q_t[k]:.1f} m at "
          f"{t_s[k] / 3600:.2f} h ({100 * q_t[k] / target:.1f} % of the target)")
    print(f"  runs beyond the target at the end: {beyond} of {n} (99.9 % binomial bound "
          f"for P(outside) = {1 - p:g}: {allowed}) -> "
          + ("meets the target" if beyond <= allowed and q_t.max() <= target else "MISSES"))
    cpu_run = float(np.mean(cpu)) if cpu else float("nan")
    full = cpu_run * FULL_RUNS * FULL_S / dur
    print(f"  CPU per run {cpu_run:.1f} s ({dur / 3600:g} h); the full size ({FULL_RUNS} x 72 h) "
          + ("is this run" if n >= FULL_RUNS and dur >= FULL_S else
             f"would take about {full:.0f} CPU s = {full / max(1, a.workers) / 60:.0f} min "
             f"on {a.workers} workers (extrapolated)"))


def main() -> None:
    a = parse()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(a.out) if a.out else Path(tmp) / "budget"
        s_budget = run_budget(a, out)
        yaml_path = out / f"allocation-{a.mode}.yaml"
        t0 = time.perf_counter()
        mc, t_s, radial, cpu = run_mc(a, yaml_path, Path(tmp) / "mc")
        report(a, s_budget, mc, t_s, radial, cpu, time.perf_counter() - t0)
        print(f"  allocation YAML: {yaml_path}" + ("" if a.out else " (temporary)"))


if __name__ == "__main__":
    main()
