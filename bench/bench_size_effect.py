#!/usr/bin/env python3
"""Size effect and lever-arm compensation: simulation vs linear model (prints; never asserts).

    source install/setup.bash && .venv/bin/python bench/bench_size_effect.py [--duration 24h]

Issue 14's target: "each new deterministic term alone, 24 h: simulation vs linear model
within 1 % of the peak, with yuan16 and with the gimbal held". Scenario ``ideal`` (no other
error, INS from the true state) with the accelerometers at their own positions
(``imu.accel.position_{x,y,z}_m``, block axes, relative to ``imu.lever_arm_m`` = 0):

* ``axial``: each accelerometer 5 cm out along its own axis. Then ``[lever(p_i)]_i`` keeps
  only the diagonal of ``Omega^2 + dOmega/dt``: the centripetal ``-(|w|^2 - w_i^2) d``,
  sign-definite (the tangential term and the rate steps are skew: no diagonal);
* ``cyclic``: x at 5 cm along y, y along z, z along x: the centripetal diagonal vanishes
  (single-axis turns), what is left is the tangential term / rate steps (and Coriolis);
* ``general``: a realistic layout of a navigation-grade block (a few cm, all components);
* ``common``: all three at one point 5 cm out (a plain lever arm: the sensors measure the
  motion of one point, whose displacement stays bounded).

For each: the peak radial error of the simulation without and with
``ins.lever_arm_compensation`` (the INS given the exact positions), of the linear model, and
``max |linear - simulation|`` over E and N, for yuan16 and with the gimbal held
(``turntable.sequence=none``); then a 1 mm and a 5 mm calibration error of the INS's
positions (every component); then the CPU time of the compensation alone and of navgrade
with and without it (whole runs: on a shared machine their difference is within the noise).
"""
from __future__ import annotations

import argparse
import time

import numpy as np

import rins_analytic as an
from rins_tools.batch import simulate
from rins_tools.scenario import load_scenario

LAYOUTS: dict[str, tuple[tuple[float, float, float], ...]] = {
    "axial": ((0.05, 0.0, 0.0), (0.0, 0.05, 0.0), (0.0, 0.0, 0.05)),
    "cyclic": ((0.0, 0.05, 0.0), (0.0, 0.0, 0.05), (0.05, 0.0, 0.0)),
    "general": ((0.04, 0.012, -0.008), (-0.015, 0.035, 0.01), (0.006, -0.02, 0.03)),
    "common": ((0.05, 0.0, 0.0), (0.05, 0.0, 0.0), (0.05, 0.0, 0.0)),
}


def _vec(v) -> str:
    return "[" + ",".join(f"{x:g}" for x in v) + "]"


def imu_sets(layout) -> list[str]:
    """``--set`` items placing the accelerometers (relative to imu.lever_arm_m = 0)."""
    return [f"imu.accel.position_{a}_m={_vec(p)}" for a, p in zip("xyz", layout)]


def ins_sets(layout, error_m: float = 0.0) -> list[str]:
    """``--set`` items switching the compensation on with the INS's positions (plus a
    calibration error on every component)."""
    return ["ins.lever_arm_compensation=true"] + [
        f"ins.accel_position_{a}_m={_vec(np.asarray(p) + error_m)}" for a, p in zip("xyz", layout)]


def compare(sets: list[str], duration: str) -> dict:
    """Simulation and linear model of ``ideal`` with ``sets``: peaks and differences [m]."""
    sc = load_scenario("ideal", sets, duration)
    c0 = time.process_time()
    sim = simulate(sc)
    c1 = time.process_time()
    lin = an.run_linear_model(sc)
    k = np.searchsorted(lin.t_ns, sim.t_ns)
    e = sim.errors
    diff = max(np.abs(lin.east_m[k] - e.lon_error_m).max(),
               np.abs(lin.north_m[k] - e.lat_error_m).max())
    return {"sim": float(np.max(e.radial_error_m)), "lin": float(lin.radial_m.max()),
            "diff": float(diff), "cpu_sim": c1 - c0}


def _row(label: str, r: dict) -> str:
    rel = 100.0 * r["diff"] / r["sim"] if r["sim"] > 0 else float("nan")
    return (f"  {label:24s} sim peak {r['sim']:10.4g} m  linear {r['lin']:10.4g} m  "
            f"|lin-sim| {r['diff']:9.3g} m = {rel:8.4f} % of peak  (sim CPU {r['cpu_sim']:.1f} s)")


def kernel_cpu(duration_s: float, rate_hz: float = 100.0) -> float:
    """CPU seconds of the compensation alone over ``duration_s`` of samples, in batch-sized
    chunks (:class:`rins_ins.lever_arm.LeverArmCompensator`)."""
    from rins_common.timing import sample_times_ns
    from rins_ins.lever_arm import LeverArmCompensator

    comp = LeverArmCompensator(np.asarray(LAYOUTS["general"]))
    n = 1 << 17
    t = sample_times_ns(rate_hz, 0, n + 1)
    dth = np.random.default_rng(0).standard_normal((n, 3)) * 1e-3
    dv = 10.0 * dth
    comp.apply(t, dth, dv)                                      # compiled once
    chunks = max(1, int(round(duration_s * rate_hz / n)))
    c0 = time.process_time()
    for _ in range(chunks):
        comp.apply(t, dth, dv)
    return time.process_time() - c0


def navgrade_cpu(duration: str) -> None:
    """CPU of navgrade with and without the compensation (its lever arm compensated)."""
    sc0 = load_scenario("navgrade", [], "30min")
    lever = sc0.imu.lever_arm_m
    comp = ["ins.lever_arm_compensation=true"] + [
        f"ins.accel_position_{a}_m={_vec(lever)}" for a in "xyz"]
    simulate(load_scenario("navgrade", comp, "30min"))          # kernels loaded
    for label, sets in (("off", []), ("on", comp), ("off", []), ("on", comp)):
        sc = load_scenario("navgrade", sets, duration)
        c0 = time.process_time()
        r = simulate(sc)
        cpu = time.process_time() - c0
        print(f"  navgrade {duration}, compensation {label:3s}: CPU {cpu:6.2f} s, "
              f"radial peak {float(np.max(r.errors.radial_error_m)):8.2f} m")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", default="24h")
    ap.add_argument("--layout", action="append", default=None, choices=list(LAYOUTS))
    ap.add_argument("--no-cpu", action="store_true", help="skip the navgrade CPU figures")
    args = ap.parse_args()
    d = args.duration
    floor = compare([], d)
    print(f"== size effect, ideal, {d} (floor: sim peak {floor['sim']:.3g} m) ==")
    for name in args.layout or list(LAYOUTS):
        lay = LAYOUTS[name]
        print(f"{name}: x {_vec(lay[0])}, y {_vec(lay[1])}, z {_vec(lay[2])} m")
        for seq in ("yuan16", "none"):
            base = imu_sets(lay) + [f"turntable.sequence={seq}"]
            print(_row(f"{seq}, uncompensated", compare(base, d)))
            print(_row(f"{seq}, compensated", compare(base + ins_sets(lay), d)))
        for err in (1e-3, 5e-3):
            print(_row(f"yuan16, {1e3 * err:g} mm calibration",
                       compare(imu_sets(lay) + ins_sets(lay, err), d)))
    if not args.no_cpu:
        print("== CPU (the compensation kernel per sample) ==")
        sec = load_scenario("ideal", [], d).duration_s
        print(f"  the compensation alone, {d} at 100 Hz: CPU {kernel_cpu(sec):.3f} s")
        navgrade_cpu(d)


if __name__ == "__main__":
    main()
