"""Accuracy and speed figures of the analytic error model (prints; never asserts).

    python bench/bench_analytic.py [--quick] [--no-ms]

* the linear model against the simulation (M&S, the batch engine) and against eq. (16)
  for paper-fig2-fixed, paper-fig2 and paper-fig3 over 24 h;
* the Fig. 3 / Fig. 2 peak ratio (paper: ~52 predicted, ~60 observed);
* the paper's closed form against the linear model at the once-per-cycle samples
  (with the paper's Schuler frequency and with the Earth-rate-coupled one);
* run times: linear model 24 h (periodic inputs, and the sequential path with a
  temperature-dependent term), 14 days, and the covariance tracker over 24 h for
  navgrade (bulk, and the per-output online calls of the INS node).
"""
from __future__ import annotations

import argparse
import math
import time

import numpy as np

import rins_analytic as an
from rins_analytic import closed_form as cf
from rins_common import earth
from rins_common.units import DEG_H, NS
from rins_tools.scenario import load_scenario


def _ms(sc):
    from rins_tools.batch import simulate
    t0 = time.perf_counter()
    r = simulate(sc)
    return r.t_ns, np.asarray(r.errors.lat_error_m), np.asarray(r.errors.lon_error_m), \
        time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="2 h instead of 24 h")
    ap.add_argument("--no-ms", action="store_true", help="skip the simulation")
    args = ap.parse_args()
    dur = "2h" if args.quick else None
    peaks = {}
    print("== linear model vs simulation (M&S) and closed form ==")
    for name in ("paper-fig2-fixed", "paper-fig2", "paper-fig3"):
        sc = load_scenario(name, duration=dur)
        lin = an.run_linear_model(sc)
        peak = np.abs(lin.north_m).max()
        peaks[name] = peak
        line = f"{name:17s} linear peak {peak:9.4g} m ({lin.wall_s:.2f} s)"
        if not args.no_ms:
            t_ns, lat, lon, wall = _ms(sc)
            k = np.searchsorted(lin.t_ns, t_ns)
            dl = np.abs(lin.north_m[k] - lat).max() / np.abs(lat).max()
            de = np.abs(lin.east_m[k] - lon).max() / np.abs(lon).max()
            line += (f" | M&S peak {np.abs(lat).max():9.4g} m ({wall:.1f} s), |lin-M&S| "
                     f"{100 * dl:.3f} % (lat) {100 * de:.3f} % (lon) of peak")
        print(line)
        sched = sc.turntable.schedule()
        terms = cf.GyroTerms.from_imu(an.deterministic_config(sc.imu))
        tc = cf.cycle_times_s(sched, sc.duration_s)
        ref = np.interp(tc, lin.t_s, lin.north_m)
        for coupled in (False, True):
            got = cf.latitude_error_m(sched, sc.site.lat_rad, 0.0, tc, terms.bias, terms.k,
                                      coupled=coupled)
            print(f"{'':17s} closed form ({'coupled w_s' if coupled else 'paper w_s  '}) vs "
                  f"linear at {len(tc)} cycle samples: {100 * np.abs(got - ref).max() / peak:.2f} "
                  "% of peak")
        if name == "paper-fig2-fixed":
            lat = sc.site.lat_rad
            W, ws = earth.OMEGA_IE, 2 * math.pi / earth.schuler_period_s(lat)
            wf = W * math.sin(lat)
            t = lin.t_s
            rm, _ = earth.principal_radii(lat, 0.0)
            eq16 = -0.01 * DEG_H * (np.sin(W * t) / W - np.sin(ws * t) * np.cos(wf * t) / ws) * rm
            rel = 100 * np.abs(lin.north_m - eq16).max() / np.abs(eq16).max()
            print(f"{'':17s} linear vs eq. (16): {rel:.3f} % of peak")
    print(f"Fig. 3 / Fig. 2 peak ratio (linear model): "
          f"{peaks['paper-fig3'] / peaks['paper-fig2']:.2f} (paper: ~52 predicted, ~60 observed)")

    print("== run times ==")
    sc = load_scenario("paper-fig3", duration="14d")
    t0 = time.perf_counter()
    an.run_linear_model(sc)
    print(f"linear model paper-fig3 14 d (periodic inputs): {time.perf_counter() - t0:.2f} s")
    sc = load_scenario("paper-fig2", sets=["imu.gyro.bias_tc_deg_h_per_degc=[0.001,0,0]",
                                           "imu.temperature.warmup_rise_degc=5"], duration=dur)
    t0 = time.perf_counter()
    an.run_linear_model(sc)
    print(f"linear model, temperature term (sequential IMU-model inputs, {sc.duration_s / 3600:g} h "
          f"at {sc.imu.rate_hz:g} Hz): {time.perf_counter() - t0:.2f} s")
    sc = load_scenario("navgrade", duration=dur)
    tr = an.CovarianceTracker.from_scenario(sc)
    t_out = np.arange(1, int(sc.duration_s) + 1) * NS
    t0 = time.perf_counter()
    cov = tr.position_covariances_enu(t_out)
    wall = time.perf_counter() - t0
    print(f"covariance tracker navgrade {sc.duration_s / 3600:g} h, {len(tr.constants)} random "
          f"constants, type {tr.covariance_type}: bulk {wall:.2f} s; final 1-sigma E/N "
          f"{math.sqrt(cov[-1, 0, 0]):.1f} / {math.sqrt(cov[-1, 1, 1]):.1f} m")
    if tr.approximations:
        print("  approximated: " + "; ".join(tr.approximations))
    tr = an.CovarianceTracker.from_scenario(sc)
    n = min(3600, len(t_out))
    t0 = time.perf_counter()
    for t in t_out[:n]:
        tr.position_covariance_enu(int(t))
    print(f"covariance tracker online (one call per 1 Hz output): "
          f"{1e3 * (time.perf_counter() - t0) / n:.3f} ms per call")


if __name__ == "__main__":
    main()
