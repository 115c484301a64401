#!/usr/bin/env python3
"""The INS's error-free floor against the IMU rate (issue 13), printed.

Run inside the rins environment::

    source install/setup.bash && .venv/bin/python bench/bench_ins_rate_floor.py [--duration 2h]

The ``ideal`` scenario (yuan16: 180 deg turns at 12 deg/s, no sensor error; or
``--scenario``) for ``--duration`` (default 2 h) at IMU rates of 1, 10, 50, 100 and
200 Hz, with both mechanizations (``ins.mechanization: geodetic`` and ``wander``);
prints the peak radial error [m] and the peak horizontal velocity error [m/s] (below
about 1e-8 m/s the position increments of a step, ``v dt / R``, are below the float64
resolution of the position, so a zero position floor means "below that", the velocity
floor tells the rest). The table is in docs/navigation.md ("Floor against the IMU rate").
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from rins_common.errors import UserError
from rins_tools.batch import simulate
from rins_tools.scenario import load_scenario

RATES_HZ = (1.0, 10.0, 50.0, 100.0, 200.0)
MECHANIZATIONS = ("geodetic", "wander")


def floor(scenario: str, rate_hz: float, mechanization: str, duration: str,
          sets: list[str]) -> tuple[float, float]:
    """Peak radial error [m] and peak horizontal velocity error [m/s] of ``scenario`` at
    ``rate_hz`` over ``duration`` (NaN when the scenario refuses the mechanization)."""
    try:
        sc = load_scenario(scenario, [f"imu.rate_hz={rate_hz:g}",
                                      f"ins.mechanization={mechanization}", *sets], duration)
    except UserError:
        return float("nan"), float("nan")
    e = simulate(sc).errors
    return (float(np.max(e.radial_error_m)),
            float(np.max(np.hypot(e.velocity_error_enu[:, 0], e.velocity_error_enu[:, 1]))))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="ideal", help="scenario (default ideal)")
    ap.add_argument("--duration", default="2h", help="run length (default 2h)")
    ap.add_argument("--rates", default=",".join(f"{r:g}" for r in RATES_HZ),
                    help="comma-separated IMU rates [Hz]")
    ap.add_argument("--set", action="append", default=[], dest="sets",
                    help="extra scenario KEY=VALUE (repeatable)")
    args = ap.parse_args()
    rates = [float(r) for r in args.rates.split(",")]
    t0 = time.process_time()
    for m in MECHANIZATIONS:    # compile the kernels outside the figures
        floor(args.scenario, 100.0, m, "60s", args.sets)
    print(f"{args.scenario}, {args.duration}, peak radial error [m] and peak horizontal "
          f"velocity error [m/s] {' '.join(args.sets)}")
    print(f"{'rate Hz':>8}" + "".join(f"{m + ' m':>14}{m + ' m/s':>14}"
                                      for m in MECHANIZATIONS))
    for rate in rates:
        row = [v for m in MECHANIZATIONS for v in floor(args.scenario, rate, m,
                                                         args.duration, args.sets)]
        print(f"{rate:8g}" + "".join(f"{v:14.3g}" for v in row), flush=True)
    print(f"cpu {time.process_time() - t0:.0f} s")


if __name__ == "__main__":
    main()
