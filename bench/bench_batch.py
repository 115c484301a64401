#!/usr/bin/env python3
"""Batch engine figures: wall time and peak memory of long runs, accuracy floors.

Run inside the rins environment (after ``./rins`` has set itself up)::

    source install/setup.bash && .venv/bin/python bench/bench_batch.py [--quick]

Targets (issue 7): navgrade 24 h at 100 Hz <= 15 s wall and <= 1 GB peak; 14 days <= 4 min
with the same memory bound; ideal 24 h keeps the INS floor (< 0.05 m). Issue 15: navgrade
24 h at 100 Hz <= 3.0 s of CPU (``cpu s``, the run's process CPU time, the kernels already
compiled; on a machine shared with other jobs wall time grows with the load, CPU much less).
Each case runs in a fresh process so the peak memory (ru_maxrss) is that case's own.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys

CASE = r"""
import json, resource, sys, time
import numpy as np
from rins_tools.batch import simulate
from rins_tools.scenario import load_scenario
sc = load_scenario(sys.argv[1], sys.argv[3:], sys.argv[2])
# numba's kernels loaded first, the cycle tables' paths too (> 1 cycle), outside the figures
simulate(load_scenario("ideal", [], "30min"))
t0, c0 = time.perf_counter(), time.process_time()
r = simulate(sc)
wall, cpu = time.perf_counter() - t0, time.process_time() - c0
e = r.errors
print(json.dumps({"scenario": sys.argv[1], "duration": sys.argv[2], "wall_s": wall, "cpu_s": cpu,
                  "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                  "samples": r.imu_samples,
                  "us_per_sample": wall / r.imu_samples * 1e6,
                  "lat_peak_m": float(np.max(np.abs(e.lat_error_m))),
                  "radial_peak_m": float(np.max(e.radial_error_m)),
                  "radial_final_m": float(e.radial_error_m[-1])}))
"""


def run(scenario: str, duration: str, *sets: str) -> dict:
    out = subprocess.run([sys.executable, "-c", CASE, scenario, duration, *sets], check=True,
                         capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="skip the 14-day run")
    args = ap.parse_args()
    run("ideal", "30min")   # compile and cache the kernels once, outside the figures
    cases = [("navgrade", "24h", 15.0), ("ideal", "24h", None), ("paper-fig2", "24h", None),
             ("paper-fig3", "24h", None)]
    if not args.quick:
        cases.append(("navgrade", "14d", 240.0))
    print(f"{'scenario':<12}{'duration':>9}{'wall s':>9}{'target':>8}{'cpu s':>8}{'peak MB':>9}"
          f"{'us/sample':>10}{'lat peak m':>12}{'radial peak m':>15}")
    res = {}
    # navgrade aligns itself (gyrocompass, the first 10 min): its truth-aligned figure beside
    cases.insert(1, ("navgrade:truth", "24h", None))
    for name, dur, target in cases:
        scen, _, mode = name.partition(":")
        r = run(scen, dur, *((f"ins.alignment={mode}",) if mode else ()))
        res[(name, dur)] = r
        print(f"{name:<12}{dur:>9}{r['wall_s']:9.1f}{(f'{target:.0f}' if target else '-'):>8}"
              f"{r['cpu_s']:8.2f}"
              f"{r['peak_rss_mb']:9.0f}{r['us_per_sample']:10.3f}{r['lat_peak_m']:12.4g}"
              f"{r['radial_peak_m']:15.4g}")
    f2 = res[("paper-fig2", "24h")]["lat_peak_m"]
    f3 = res[("paper-fig3", "24h")]["lat_peak_m"]
    print(f"\npaper-fig3 / paper-fig2 peak latitude error over 24 h: {f3 / f2:.1f} "
          "(paper: about 52 predicted, about 60 observed)")
    print(f"ideal 24 h peak radial error: {res[('ideal', '24h')]['radial_peak_m']:.2e} m "
          "(target < 0.05 m)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
