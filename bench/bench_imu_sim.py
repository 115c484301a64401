#!/usr/bin/env python3
"""IMU emulator throughput: truth increments + error model, as the batch engine calls them.

Prints samples per second for the error-free IMU (``ideal``) and for ``navgrade`` (every
error and noise term on), in chunks of 100k samples, and the wall time of 24 h at 100 Hz.

    python bench/bench_imu_sim.py [--hours H] [--chunk N] [--rate HZ]
"""
from __future__ import annotations

import argparse
import time

from rins_common.timing import sample_times_ns
from rins_imu_sim.model import ImuModel
from rins_kinematics.truth import Truth
from rins_tools.scenario import load_scenario


def run(scenario: str, hours: float, chunk: int, rate: float | None) -> None:
    sets = [f"imu.rate_hz={rate}"] if rate else []
    sc = load_scenario(scenario, sets)
    truth = Truth(sc.turntable.schedule(), sc.site)
    model = ImuModel(sc.imu)
    n_total = int(round(hours * 3600.0 * sc.imu.rate_hz))
    # compile and warm up outside the timing (numba caches on disk after the first run)
    t = sample_times_ns(sc.imu.rate_hz, 0, 11)
    ImuModel(sc.imu).measure(t, *truth.increments(t))
    t_truth = t_model = 0.0
    k = 0
    while k < n_total:
        k1 = min(k + chunk, n_total)
        t = sample_times_ns(sc.imu.rate_hz, k, k1 + 1)
        a = time.perf_counter()
        dth, dv = truth.increments(t)
        b = time.perf_counter()
        model.measure(t, dth, dv)
        c = time.perf_counter()
        t_truth += b - a
        t_model += c - b
        k = k1
    wall = t_truth + t_model
    print(f"{scenario:9s} {n_total:>10d} samples at {sc.imu.rate_hz:g} Hz ({hours:g} h): "
          f"truth {t_truth:6.2f} s ({n_total / t_truth / 1e6:5.2f} M/s), "
          f"model {t_model:6.2f} s ({n_total / t_model / 1e6:5.2f} M/s), "
          f"total {wall:6.2f} s = {n_total / wall / 1e6:5.2f} M samples/s")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=24.0)
    ap.add_argument("--chunk", type=int, default=100_000)
    ap.add_argument("--rate", type=float, default=None, help="override imu.rate_hz")
    args = ap.parse_args()
    for name in ("ideal", "navgrade"):
        run(name, args.hours, args.chunk, args.rate)


if __name__ == "__main__":
    main()
