"""Moving-base figures (issue 13): the floors of ideal-transit and polar-transit, printed.

Run after ``source install/setup.bash``: ``.venv/bin/python bench/bench_vehicle.py``
(``--quick`` for 2 h runs). Targets: ideal-transit 24 h at 100 Hz peak horizontal error
< 0.05 m; polar-transit 12 h < 0.05 m.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from rins_tools.batch import simulate
from rins_tools.scenario import load_scenario

CASES = (("ideal-transit", "24h", 0.05), ("polar-transit", "12h", 0.05),
         ("ideal-transit", "24h", None, "vehicle.sea_state=none"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="2 h runs instead")
    args = ap.parse_args()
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
