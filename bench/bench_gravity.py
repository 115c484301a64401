#!/usr/bin/env python3
"""The gravity field's terms alone, 24 h: simulation against the linear model (issue 14).

Run inside the rins environment (after ``./rins`` has set itself up)::

    source install/setup.bash && .venv/bin/python bench/bench_gravity.py [--duration 24h]

Each case is the ``ideal`` scenario (no sensor error, truth alignment) with one
``site.gravity.*`` term, under ``yuan16`` and with the gimbal held (``none``), and a
transit through the seeded random field (``ideal-transit``). Target: the linear model
(``rins_analytic.runner.run_linear_model``, which carries the disturbance as a
specific-force error fixed in ENU) within 1 % of the simulation's peak horizontal error.
Printed: both peaks and their largest difference over the run as % of the peak. The
anomaly reaches only the vertical channel, which ``ins.vertical: hold`` keeps: both
peaks are then at the floor (below :data:`FLOOR_M`) and the line says so.
"""
from __future__ import annotations

import argparse

import numpy as np

from rins_analytic.runner import run_linear_model
from rins_common.timing import sample_index
from rins_tools.batch import simulate
from rins_tools.scenario import load_scenario

#: Peaks below this are the error-free floor, not a term's effect [m].
FLOOR_M = 1e-3

CASES = (
    ("ideal", "yuan16", ["site.gravity.deflection_xi_arcsec=5"]),
    ("ideal", "none", ["site.gravity.deflection_xi_arcsec=5"]),
    ("ideal", "yuan16", ["site.gravity.deflection_eta_arcsec=-3"]),
    ("ideal", "none", ["site.gravity.deflection_eta_arcsec=-3"]),
    ("ideal", "yuan16", ["site.gravity.anomaly_mgal=30", "ins.vertical=hold"]),
    ("ideal-transit", "yuan16", ["site.gravity.random_anomaly_mgal=30"]),
)


def compare(name: str, sequence: str, sets: list[str], duration: str) -> dict:
    """Simulation and linear model of one case: peaks and the worst difference [m]."""
    sc = load_scenario(name, sets + [f"turntable.sequence={sequence}"], duration)
    sim = simulate(sc)
    lin = run_linear_model(sc)
    e = sim.errors
    # the model's grid stamps are sample stamps: compare at the simulation's output stamps
    k = np.searchsorted(lin.t_ns, e.t_ns)
    ok = (k < len(lin.t_ns)) & (lin.t_ns[np.minimum(k, len(lin.t_ns) - 1)] == e.t_ns)
    d_n = np.abs(e.lat_error_m[ok] - lin.north_m[k[ok]])
    d_e = np.abs(e.lon_error_m[ok] - lin.east_m[k[ok]])
    peak = float(np.max(e.radial_error_m))
    return {"peak_sim_m": peak, "peak_lin_m": float(np.max(lin.radial_m)),
            "diff_pct": 100.0 * float(max(d_n.max(), d_e.max())) / max(peak, 1e-300),
            "stamps": int(ok.sum()), "rate": sc.imu.rate_hz,
            "samples": sample_index(sc.imu.rate_hz, int(sc.duration_s * 1e9))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", default="24h", help="simulated span (default 24h)")
    args = ap.parse_args()
    print(f"{'scenario':14s} {'sequence':8s} {'term':42s} {'sim peak m':>11s} "
          f"{'lin peak m':>11s} {'max |sim-lin|':>14s}")
    worst = 0.0
    for name, seq, sets in CASES:
        r = compare(name, seq, sets, args.duration)
        floor = max(r["peak_sim_m"], r["peak_lin_m"]) < FLOOR_M
        if not floor:
            worst = max(worst, r["diff_pct"])
        diff = "   both at the floor" if floor else f"{r['diff_pct']:12.4f} %"
        print(f"{name:14s} {seq:8s} {' '.join(sets):42s} {r['peak_sim_m']:11.4g} "
              f"{r['peak_lin_m']:11.4g} {diff}", flush=True)
    print(f"worst difference {worst:.4f} % of the peak (target < 1 %: "
          f"{'met' if worst < 1.0 else 'NOT met'})")


if __name__ == "__main__":
    main()
