"""Servo errors: simulation vs linear model, each term alone (prints; never asserts).

    python bench/bench_servo.py [--duration 24h] [--settling-arcsec 30] [--ripple-percent 5]

Issue 14's target: "Each new deterministic term alone, 24 h: simulation vs linear model
within 1 % of the peak, with yuan16 and with the gimbal held". The error set is navgrade's
deterministic part (every noise term off, random constants drawn from ``imu.seed``; the INS
started from the true state, ``ins.alignment=truth``). For each sequence (``yuan16`` and
``none``, the gimbal held) and each servo term (none, settling, ripple) the batch
simulation and the linear model run over the same span; printed per axis (N, E): the peak
of the simulation, ``max |linear - simulation|`` in % of it, and the change the term makes
(simulation and linear model, with and without the term) with the linear model's error on
it. With the gimbal held there are no turns: a servo term changes nothing (the
difference is printed, and is exactly 0).
"""
from __future__ import annotations

import argparse
import time

import numpy as np

import rins_analytic as an
from rins_imu_sim.config import NOISE_TERMS
from rins_tools.batch import simulate
from rins_tools.scenario import load_scenario

NOISE_OFF: tuple[str, ...] = tuple(f"imu.{t.sensor}.{t.key}=0" for t in NOISE_TERMS) + (
    "ins.alignment=truth",)


def terms(settling_arcsec: float, ripple_percent: float) -> dict[str, tuple[str, ...]]:
    """The ``--set`` items of each case (the nominal one first)."""
    return {"nominal": (),
            "settling": (f"turntable.servo.settling_arcsec={settling_arcsec:g}",),
            "ripple": (f"turntable.servo.ripple_percent={ripple_percent:g}",
                       "turntable.servo.ripple_cycles_per_turn=3",
                       "turntable.servo.ripple_phase_deg=30")}


def run(sequence: str, sets: tuple[str, ...], duration: str) -> dict:
    """Linear model and simulation of one case: N, E position errors (2, M) each, CPU s."""
    sc = load_scenario("navgrade", NOISE_OFF + (f"turntable.sequence={sequence}",) + sets,
                       duration)
    c0 = time.process_time()
    lin = an.run_linear_model(sc)
    c1 = time.process_time()
    sim = simulate(sc, keep=("lat_error_m", "lon_error_m"))
    c2 = time.process_time()
    k = np.searchsorted(lin.t_ns, sim.t_ns)
    if not np.array_equal(lin.t_ns[np.minimum(k, len(lin.t_ns) - 1)], sim.t_ns):
        raise RuntimeError("linear model and simulation stamps differ")
    return {"lin": np.stack([lin.north_m[k], lin.east_m[k]]),
            "sim": np.stack([np.asarray(sim.errors.lat_error_m),
                             np.asarray(sim.errors.lon_error_m)]),
            "cpu_lin": c1 - c0, "cpu_sim": c2 - c1}


def report(sequence: str, cases: dict[str, tuple[str, ...]], duration: str) -> None:
    out = {name: run(sequence, sets, duration) for name, sets in cases.items()}
    base = out["nominal"]
    for name, r in out.items():
        parts = []
        for axis, label in enumerate("NE"):
            peak = float(np.max(np.abs(r["sim"][axis])))
            diff = float(np.max(np.abs(r["lin"][axis] - r["sim"][axis])))
            text = f"{label} peak {peak:8.2f} m, |lin-sim| {100 * diff / peak:.3f} %"
            if name != "nominal":
                d_sim = r["sim"][axis] - base["sim"][axis]
                d_lin = r["lin"][axis] - base["lin"][axis]
                ds, dl = float(np.max(np.abs(d_sim))), float(np.max(np.abs(d_lin)))
                err = float(np.max(np.abs(d_lin - d_sim)))
                text += (f", change sim {ds:.4g} m lin {dl:.4g} m (error "
                         + (f"{100 * err / ds:.2f} % of it)" if ds else f"{err:.3g} m)"))
            parts.append(text)
        print(f"{sequence:8s} {name:9s} " + " | ".join(parts)
              + f"  (CPU linear {r['cpu_lin']:.1f} s, sim {r['cpu_sim']:.1f} s)", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", default="24h")
    ap.add_argument("--settling-arcsec", type=float, default=30.0)
    ap.add_argument("--ripple-percent", type=float, default=5.0)
    ap.add_argument("--sequence", action="append", default=None)
    args = ap.parse_args()
    cases = terms(args.settling_arcsec, args.ripple_percent)
    print(f"== servo terms, navgrade deterministic errors (noise off), {args.duration}; "
          f"settling {args.settling_arcsec:g} arcsec 1-sigma, ripple {args.ripple_percent:g} "
          "% x 3 per turn ==", flush=True)
    for sequence in args.sequence or ["yuan16", "none"]:
        report(sequence, cases, args.duration)


if __name__ == "__main__":
    main()
