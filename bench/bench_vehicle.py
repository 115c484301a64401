"""Moving-base figures (issue 13): the floors of ideal-transit and polar-transit, printed.

Run after ``source install/setup.bash``: ``.venv/bin/python bench/bench_vehicle.py``
(``--quick`` for 2 h runs, ``--speed`` for the speed lines only). Targets: ideal-transit
24 h at 100 Hz peak horizontal error < 0.05 m; polar-transit 12 h < 0.05 m; batch speed of
ship-transit 24 h within 1.5x of the moored navgrade 24 h (CPU time of this process, which
other processes on the machine do not inflate as they do the wall time).
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from rins_tools.batch import simulate
from rins_tools.scenario import load_scenario

CASES = (("ideal-transit", "24h", 0.05), ("polar-transit", "12h", 0.05),
         ("ideal-transit", "24h", None, "vehicle.sea_state=none"))


SPEED = ("navgrade", "ship-transit")


def speed(duration: str) -> None:
    """Wall and CPU time of the moored navgrade run and of ship-transit, and their ratio."""
    cpu = {}
    for name in SPEED:
        simulate(load_scenario(name, [], "60s"))             # compile the kernels first
        sc = load_scenario(name, [], duration)
        c0, w0 = time.process_time(), time.perf_counter()
        simulate(sc)
        cpu[name] = time.process_time() - c0
        print(f"{name:14s} {sc.duration_s / 3600:5.1f} h  wall {time.perf_counter() - w0:6.1f} s"
              f"  CPU {cpu[name]:6.1f} s", flush=True)
    ratio = cpu["ship-transit"] / cpu["navgrade"]
    print(f"ship-transit / navgrade CPU ratio {ratio:.2f} (target <= 1.5: "
          f"{'met' if ratio <= 1.5 else 'NOT met'})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="2 h runs instead")
    ap.add_argument("--speed", action="store_true", help="only the speed lines")
    args = ap.parse_args()
    speed("2h" if args.quick else "24h")
    if args.speed:
        return
    for name, dur, target, *sets in CASES:
        sc = load_scenario(name, sets, "2h" if args.quick else dur)
        t0 = time.perf_counter()
        res = simulate(sc)
        wall = time.perf_counter() - t0
        peak = float(np.max(res.errors.radial_error_m))
        met = "met" if target is not None and peak < target else "NOT met"
        verdict = "" if target is None else f" (target < {target:g} m: {met})"
        print(f"{name:14s} {' '.join(sets) or '':24s} {sc.duration_s / 3600:5.1f} h  "
              f"peak radial {peak:.4g} m{verdict}  wall {wall:.1f} s")


if __name__ == "__main__":
    main()
