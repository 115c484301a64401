#!/usr/bin/env python3
"""Monte Carlo throughput: N runs of navgrade on the embedded Dask cluster, 1 and 2 workers.

Run inside the rins environment (after ``./rins`` has set itself up)::

    source install/setup.bash && .venv/bin/python bench/bench_montecarlo.py [--quick]
    .venv/bin/python bench/bench_montecarlo.py --runs 20 --duration 24h   # a sample, extrapolated

Targets (issue 15): 100 runs of navgrade 24 h at 100 Hz in at most 3 minutes with the
embedded cluster on this 2-core machine, and 2 workers at least 1.8x faster than 1.
Each study is timed end to end as a user sees it (cluster start, every run, the
covariance task, results written to a fresh directory, summary and plots), with the
runs' own wall and CPU seconds on their workers. Beside it, the machine's own 2-vs-1
ceiling: one run of the same scenario in a plain process, alone and then two at once
(no Dask), so that a speed-up below 1.8x can be told apart into Dask overhead
(study < ceiling) and the machine (the ceiling itself: shared cores, memory, other load). With fewer
runs than the target, the 100-run time is extrapolated linearly from the study's wall
time per run (printed as such; the fixed cluster start-up then counts a little high).
"""
from __future__ import annotations

import argparse
import io
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from rins_tools.study import build_definition, run_study

TARGET_RUNS = 100
TARGET_WALL_S = 180.0
TARGET_SPEEDUP = 1.8


PLAIN_RUN = r"""
import json, sys, time
from rins_tools.batch import simulate
from rins_tools.scenario import load_scenario
sc = load_scenario("navgrade", [f"imu.rate_hz={sys.argv[2]}"], sys.argv[1])
t0, c0 = time.perf_counter(), time.process_time()
simulate(sc)
print(json.dumps({"wall_s": time.perf_counter() - t0, "cpu_s": time.process_time() - c0}))
"""


def plain_runs(duration: str, rate_hz: float, at_once: int) -> list[dict]:
    """``at_once`` runs in plain processes started together; each one's wall and CPU."""
    env = {k: v for k, v in os.environ.items() if k != "MALLOC_TRIM_THRESHOLD_"}  # a nanny's
    procs = [subprocess.Popen([sys.executable, "-c", PLAIN_RUN, duration, f"{rate_hz:g}"],
                              stdout=subprocess.PIPE, text=True, env=env) for _ in range(at_once)]
    return [json.loads(p.communicate()[0].strip().splitlines()[-1]) for p in procs]


def timed_study(runs: int, duration: str, rate_hz: float, workers: int, out: Path) -> dict:
    """One study; its wall time and the mean wall time of one run on a worker."""
    d = build_definition("montecarlo", "navgrade", [f"imu.rate_hz={rate_hz:g}"], duration, [],
                         runs, 1)
    t0 = time.perf_counter()
    outcome = run_study(d, workers=workers, out=out, stream=io.StringIO())
    wall_s = time.perf_counter() - t0
    s = outcome.summary
    assert s["runs_failed"] == 0, s["failures"]
    return {"workers": workers, "runs": runs, "wall_s": wall_s,
            "run_mean_s": s["run_wall_s"]["mean"], "run_cpu_s": s["run_cpu_s"]["mean"],
            "p95_final_m": s["radial_error_m"]["p95"][-1]}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=TARGET_RUNS, help="runs per study (default 100)")
    ap.add_argument("--duration", default="24h", help="simulated duration (default 24h)")
    ap.add_argument("--rate-hz", type=float, default=100.0, help="IMU rate (default 100)")
    ap.add_argument("--quick", action="store_true",
                    help="8 runs of 2 h: a check of the machinery, not the target figure")
    args = ap.parse_args()
    if args.quick:
        args.runs, args.duration = 8, "2h"
    results = {}
    with tempfile.TemporaryDirectory(prefix="bench-mc-") as tmp:
        plain_runs("60s", args.rate_hz, 1)                          # compile the kernels once
        (alone,) = plain_runs(args.duration, args.rate_hz, 1)
        pair = plain_runs(args.duration, args.rate_hz, 2)
        ceiling = 2 * alone["wall_s"] / max(p["wall_s"] for p in pair)
        walls = ", ".join(f"{p['wall_s']:.2f}" for p in pair)
        print(f"plain process, one run alone: {alone['wall_s']:.2f} s wall, {alone['cpu_s']:.2f} s "
              f"CPU; two at once: {walls} s wall -> "
              f"the machine's 2-vs-1 ceiling {ceiling:.2f}x", flush=True)
        for workers in (1, 2):
            r = timed_study(args.runs, args.duration, args.rate_hz, workers,
                            Path(tmp) / f"w{workers}")
            results[workers] = r
            print(f"navgrade {args.duration} at {args.rate_hz:g} Hz, {r['runs']} runs, "
                  f"{workers} worker(s): {r['wall_s']:7.1f} s wall ({r['run_mean_s']:.2f} s wall, "
                  f"{r['run_cpu_s']:.2f} s CPU per run on a worker; final radial p95 "
                  f"{r['p95_final_m']:.1f} m)", flush=True)
    speedup = results[1]["wall_s"] / results[2]["wall_s"]
    print(f"speed-up 2 vs 1 workers: {speedup:.2f}x (target >= {TARGET_SPEEDUP}x; "
          f"the machine's ceiling now {ceiling:.2f}x)")
    two = results[2]
    # what the study costs when the cores are its own: every run's CPU on the workers
    outside = max(0.0, two["wall_s"] - args.runs * two["run_mean_s"] / 2)
    cpu_bound = TARGET_RUNS * two["run_cpu_s"] / 2 + outside
    print(f"CPU-bound estimate of {TARGET_RUNS} runs on 2 otherwise idle cores: {cpu_bound:.0f} s "
          f"({two['run_cpu_s']:.2f} s CPU per run, plus the study's time outside the runs)")
    if args.runs != TARGET_RUNS:
        per_run = two["wall_s"] / args.runs
        print(f"extrapolated to {TARGET_RUNS} runs with 2 workers: {per_run * TARGET_RUNS:.0f} s "
              f"(from {args.runs} runs; target <= {TARGET_WALL_S:.0f} s for 24 h at 100 Hz)")
    else:
        print(f"{TARGET_RUNS} runs with 2 workers: {two['wall_s']:.0f} s "
              f"(target <= {TARGET_WALL_S:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
