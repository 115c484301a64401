#!/usr/bin/env python3
"""The INS's published covariance against Monte Carlo of the full simulation (issue 15).

For each random term alone (on the error-free ``ideal`` scenario, at navgrade's size), for
``navgrade`` (aligning itself), ``ship-transit`` (navgrade under way: the moving-base
tracker) and ``ship-moored`` (aligning itself in a sea), under ``yuan16`` and with the
gimbal held (``turntable.sequence=none``), runs a Monte Carlo study of the batch engine
(``rins_tools.study.runner.run_study``, the code of ``./rins montecarlo``) and prints the
sample 1-sigma of the north and east errors at 1 h, 6 h and 24 h beside the covariance
tracker's, with their ratio.

    source install/setup.bash && .venv/bin/python bench/bench_covariance.py \
        [--runs 500] [--rate 10] [--duration 24h] [--workers 2] [--only NAME ...]

Why 500 runs: the sample standard deviation of N gaussian draws has a relative standard
error of about 1 / sqrt(2 N) = 3.2 % for N = 500, so a 10 % miss is 3.2 standard errors
(two-sided p = 0.0016): a real discrepancy, not sampling noise. (200 runs: 5 %, a 10 %
miss only 2 standard errors.) The sample sigma is about the sample mean (``ddof=1``),
which removes the deterministic part of the error (the same in every run).

The IMU rate defaults to 10 Hz (``--rate``): the covariance does not depend on it (white
noise has the same spectral density, the coloured terms are drawn per sample as the
tracker assumes) and a 24 h run then costs about 0.4 s, so a 500-run study takes about
2 min on 2 cores.
"""
from __future__ import annotations

import argparse
import io
import math
import time

#: (name, base scenario, --set items): each random term alone at navgrade's size, and navgrade.
CASES: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("gyro_bias_instability", "ideal", ("imu.gyro.bias_instability_deg_h=0.0005",
                                        "imu.gyro.bias_instability_tau_s=3600")),
    ("gyro_rrw", "ideal", ("imu.gyro.rrw_deg_h_rth=0.00005",)),
    ("navgrade", "navgrade", ()),
    ("ship-transit", "ship-transit", ()),      # navgrade on a ship under way (moving base)
    ("ship-moored", "ship-moored", ()),        # moored in a sea, aligning itself
    ("accel_bias_instability", "ideal", ("imu.accel.bias_instability_ug=2",
                                         "imu.accel.bias_instability_tau_s=3600")),
    ("gyro_arw", "ideal", ("imu.gyro.arw_deg_rth=0.0007",)),
    ("accel_vrw", "ideal", ("imu.accel.vrw_ug_rthz=5",)),
    ("gyro_bias_sigma", "ideal", ("imu.gyro.bias_sigma_deg_h=0.001",)),
    ("gyro_scale_factor_sigma", "ideal", ("imu.gyro.scale_factor_sigma_ppm=1",)),
    ("gyro_misalignment_sigma", "ideal", ("imu.gyro.misalignment_sigma_arcsec=1",)),
    ("accel_bias_sigma", "ideal", ("imu.accel.bias_sigma_ug=10",)),
    ("accel_scale_factor_sigma", "ideal", ("imu.accel.scale_factor_sigma_ppm=10",)),
    ("accel_misalignment_sigma", "ideal", ("imu.accel.misalignment_sigma_arcsec=2",)),
)
SEQUENCES = ("yuan16", "none")
TOLERANCE = 0.10
#: Below this 1-sigma [m] a term is lost in the emulator's own numerical floor (0.4 mm of
#: deterministic error in 24 h of ``ideal``, docs/navigation.md), e.g. the accelerometer
#: scale factor of a moored unit (micrometres): such rows are printed, marked ``floor``,
#: and not compared.
FLOOR_M = 1e-3


def run_case(base: str, sets: list[str], args: argparse.Namespace) -> dict:
    """Summary JSON of one Monte Carlo study (``./rins montecarlo --json``)."""
    from rins_tools.study.definition import build_definition
    from rins_tools.study.runner import run_study

    definition = build_definition("montecarlo", base, sets, args.duration, [], args.runs,
                                  args.seed)
    return run_study(definition, workers=args.workers, stream=io.StringIO()).summary


def report(name: str, seq: str, summary: dict) -> tuple[int, int]:
    """Print one case's rows; return the comparisons outside the tolerance and made."""
    bad = compared = 0
    for i, t in enumerate(summary["checkpoints_s"]):
        cells = []
        for axis in ("north", "east"):
            mc = summary[f"{axis}_error_sigma_m"][i]
            cov = summary[f"covariance_sigma_{axis}_m"][i]
            ratio = mc / cov if cov else math.nan
            if max(mc, cov) < FLOOR_M:
                cells.append(f"{mc:11.4g} {cov:11.4g}  floor")
                continue
            ok = abs(ratio - 1.0) <= TOLERANCE
            bad += not ok
            compared += 1
            cells.append(f"{mc:11.4g} {cov:11.4g} {ratio:6.3f}{'' if ok else ' !'}")
        print(f"{name:26s} {seq:7s} {t / 3600:5.0f} h  " + "   ".join(cells), flush=True)
    return bad, compared


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=500)
    ap.add_argument("--rate", type=float, default=10.0, help="imu.rate_hz of every case")
    ap.add_argument("--duration", default="24h")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--only", nargs="*", default=None, help="case names to run")
    args = ap.parse_args()
    rel = 1.0 / math.sqrt(2 * args.runs)
    print(f"{args.runs} runs per case, imu.rate_hz={args.rate:g}, {args.duration}: relative "
          f"standard error of a sample sigma ~ {100 * rel:.1f} %, the {100 * TOLERANCE:.0f} % "
          f"tolerance = {TOLERANCE / rel:.1f} of them")
    print(f"{'case':26s} {'seq':7s} {'t':>7s}  {'MC sig N':>11s} {'cov sig N':>11s} "
          f"{'ratio':>6s}   {'MC sig E':>11s} {'cov sig E':>11s} {'ratio':>6s}")
    bad = total = 0
    for name, base, sets in CASES:
        if args.only and name not in args.only:
            continue
        for seq in SEQUENCES:
            t0 = time.perf_counter()
            summary = run_case(base, [*sets, f"turntable.sequence={seq}",
                                      f"imu.rate_hz={args.rate}"], args)
            n_bad, n_compared = report(name, seq, summary)
            bad += n_bad
            total += n_compared
            print(f"{'':26s} ({summary['runs_ok']} runs ok, {time.perf_counter() - t0:.0f} s)",
                  flush=True)
    print(f"{total - bad} of {total} comparisons within {100 * TOLERANCE:.0f} %")


if __name__ == "__main__":
    main()
