"""Self-alignment figures (issue 14): gyrocompass heading error against theory, and what
alignment costs navgrade over 72 h.

Prints
------
1. ``ship-moored``, 10 min gyrocompass alignment, over N seeds (``imu.seed`` 1..N): the
   RMS of the heading error at the end of the alignment, the filter's reported 1-sigma and
   the textbook limit ``sqrt(eps_E^2 + ARW^2 / T) / (W cos L)`` (rins_ins.alignment, F4)
   for the error set (target: RMS within 25 % of both).
2. ``navgrade`` 72 h: peak and final radial error with gyrocompass alignment beside the
   truth-aligned run.

    .venv/bin/python bench/bench_alignment.py [--seeds 50] [--hours 72] [--skip-navgrade]
"""
from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from rins_common.units import ARCMIN, DEG_H
from rins_ins.alignment import textbook_heading_sigma_rad
from rins_tools.batch import BatchEngine, simulate
from rins_tools.scenario import load_scenario


def align_once(name: str, seed: int, sets: tuple[str, ...] = ()) -> dict:
    """Run ``name`` only until its alignment ends; the summary's ``alignment`` entry."""
    sc = load_scenario(name, [f"imu.seed={seed}", "ins.alignment=gyrocompass", *sets])
    sc = load_scenario(name, [f"imu.seed={seed}", "ins.alignment=gyrocompass",
                              f"duration_s={sc.ins.alignment_s + 1.0}", *sets])
    eng = BatchEngine(sc)
    for _ in eng.chunks():
        if eng.nav.alignment is not None:
            break
    return eng.alignment_summary()


def east_bias_deg_h(name: str) -> float:
    """RMS east gyro bias of the error set in the paper's attitude A (x = East): the x
    constant with its drawn 1-sigma."""
    imu = load_scenario(name).imu
    return float(np.hypot(imu.gyro.bias_deg_h[0], imu.gyro.bias_sigma_deg_h))


def moored(seeds: int) -> None:
    name = "ship-moored"
    sc = load_scenario(name)
    t0 = time.process_time()
    rows = [align_once(name, s) for s in range(1, seeds + 1)]
    cpu = time.process_time() - t0
    h = np.array([r["heading_error_arcmin"] for r in rows])
    sig = np.array([r["heading_sigma_arcmin"] for r in rows])
    rms = float(np.sqrt(np.mean(h ** 2)))
    lat, T = sc.site.latitude_deg, sc.ins.alignment_s
    arw = sc.imu.gyro.arw_deg_rth
    eps_fixed = east_bias_deg_h(name)
    tb_fixed = textbook_heading_sigma_rad(lat, eps_fixed, arw, T) / ARCMIN
    tb_prior = textbook_heading_sigma_rad(lat, sc.ins.alignment_gyro_bias_sigma_deg_h, arw,
                                          T) / ARCMIN
    tb_arw = textbook_heading_sigma_rad(lat, 0.0, arw, T) / ARCMIN
    print(f"{name}: gyrocompass {T:.0f} s, {seeds} seeds ({cpu:.1f} s CPU)")
    print(f"  heading error: RMS {rms:.3f}', mean {h.mean():+.3f}', std {h.std():.3f}', "
          f"max |{np.abs(h).max():.3f}|'")
    print(f"  filter 1-sigma (mean over seeds): {sig.mean():.3f}'  RMS/sigma "
          f"{rms / sig.mean():.2f}")
    print(f"  textbook sqrt(eps_E^2 + ARW^2/T) / (W cos L), L = {lat:g} deg, T = {T:g} s, "
          f"ARW = {arw:g} deg/rt(h):")
    print(f"    ARW alone: {tb_arw:.3f}'; eps_E = filter prior "
          f"{sc.ins.alignment_gyro_bias_sigma_deg_h:g} deg/h: {tb_prior:.3f}'  "
          f"RMS/limit {rms / tb_prior:.2f}")
    print(f"    eps_E = {eps_fixed:.4f} deg/h (x bias and its sigma, gimbal held): "
          f"{tb_fixed:.3f}'")
    roll = np.array([r["roll_error_arcsec"] for r in rows])
    pitch = np.array([r["pitch_error_arcsec"] for r in rows])
    print(f"  roll RMS {np.sqrt(np.mean(roll ** 2)):.2f}\", pitch RMS "
          f"{np.sqrt(np.mean(pitch ** 2)):.2f}\"  (eps_E in deg/h = {DEG_H:.3e} rad/s per unit)")


def navgrade(hours: float) -> None:
    print(f"navgrade {hours:g} h (alignment occupies the first ins.alignment_s of it):")
    for mode in ("truth", "gyrocompass"):
        sc = load_scenario("navgrade", [f"duration_s={hours * 3600.0}", f"ins.alignment={mode}"])
        t0 = time.process_time()
        res = simulate(sc)
        rad = res.errors.radial_error_m
        al = res.extra.get("alignment")
        tail = "" if al is None else (f"  heading error {al['heading_error_arcmin']:+.3f}' "
                                      f"(1-sigma {al['heading_sigma_arcmin']:.3f}')")
        print(f"  {mode:<12} peak radial {rad.max():9.1f} m  final {rad[-1]:9.1f} m  "
              f"({time.process_time() - t0:.0f} s CPU){tail}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=50)
    ap.add_argument("--hours", type=float, default=72.0)
    ap.add_argument("--skip-navgrade", action="store_true")
    args = ap.parse_args()
    moored(args.seeds)
    if not args.skip_navgrade:
        navgrade(args.hours)
    return 0


if __name__ == "__main__":
    sys.exit(main())
