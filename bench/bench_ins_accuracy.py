#!/usr/bin/env python3
"""Accuracy figures of the strapdown INS over 24 h (prints figures; never asserts).

    source install/setup.bash && .venv/bin/python bench/bench_ins_accuracy.py [--quick]

Each case runs the cores the graph and the batch engine run: exact truth increments
(``rins_kinematics.truth``) -> the IMU error model of the scenario (``ImuModel``) ->
``rins_ins.navigator.Navigator`` (compiled strapdown), outputs at 1 Hz, errors with
``rins_ins.outputs.nav_errors`` against the moored truth.

1. ``ideal`` (yuan16, no sensor error): the numerical floor, block and vehicle frame
   (requirement: horizontal error below 0.05 m over 24 h).
2. ``paper-fig2-fixed`` (no rotation, x gyro bias 0.01 deg/h): latitude error against
   the classical closed form, eq. (16) of Kim et al. 2018 (requirement: within 1 %% of
   its peak); through the IMU error model and, independently, with the bias added to
   the truth's x increments by hand.
3. ``paper-fig2`` and ``paper-fig3`` (yuan16): peak latitude errors, their ratio
   (paper: about 52 predicted, 60 observed) and their spectrum (the Schuler band).
4. The cost of ``ins.nav_frame: vehicle`` (navigating un-rotated increments) against
   the default ``block``, with exact, quantized and late encoder angles
   (``rins_turntable.encoder.EncoderModel``), on ``ideal`` and ``paper-fig3``.
"""
from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

from rins_common import earth
from rins_common.rotation import quat_conj, quat_mul, quat_to_rotvec
from rins_common.timing import sample_times_ns
from rins_common.units import ARCSEC, DEG_H
from rins_imu_sim.model import ImuModel
from rins_ins.navigator import Navigator
from rins_ins.outputs import TruthSample, nav_errors
from rins_kinematics.truth import Truth
from rins_tools.scenario import load_scenario
from rins_turntable.encoder import EncoderModel

CHUNK = 1 << 17


def run(name: str, hours: float, nav_frame: str = "block", encoder: EncoderModel | None = None,
        x_gyro_bias_deg_h: float | None = None, output_rate_hz: float = 1.0) -> dict:
    """Navigate scenario ``name`` for ``hours``; errors at ``output_rate_hz``."""
    sc = load_scenario(name, [], f"{hours}h")
    sched, site = sc.turntable.schedule(), sc.site
    cfg = dataclasses.replace(sc.ins, nav_frame=nav_frame, output_rate_hz=output_rate_hz)
    truth = Truth(sched, site)
    model = ImuModel(sc.imu)
    nav = Navigator(site, cfg)
    enc = encoder or EncoderModel()
    gimbal = (sched.rot_vehicle_imu if enc.exact
              else (lambda ts: enc.read(sched, ts).rot_vehicle_imu))
    n = int(round(sc.duration_s * sc.imu.rate_hz))
    sols = []
    t0 = time.perf_counter()
    for k0 in range(0, n, CHUNK):
        t = sample_times_ns(sc.imu.rate_hz, k0, min(n, k0 + CHUNK) + 1)
        dth, dv = truth.increments(t)
        if x_gyro_bias_deg_h is None:
            dth, dv, _ = model.measure(t, dth, dv)
        else:   # independent of the error model: the bias added by hand
            dth[:, 0] += x_gyro_bias_deg_h * DEG_H * np.diff(t) * 1e-9
        sols.append(nav.update(t, dth, dv, gimbal))
    wall = time.perf_counter() - t0
    cat = {f: np.concatenate([getattr(s, f) for s in sols])
           for f in ("t_ns", "lat_rad", "lon_rad", "height_m", "vel_n", "rot_n_vehicle")}
    e = nav_errors(cat["lat_rad"], cat["lon_rad"], cat["height_m"], cat["vel_n"],
                   cat["rot_n_vehicle"], TruthSample(site.lat_rad, site.lon_rad, site.height_m))
    att = np.linalg.norm(quat_to_rotvec(quat_mul(cat["rot_n_vehicle"],
                                                 quat_conj(site.rot_n_vehicle))), axis=-1)
    return {"t_s": cat["t_ns"] * 1e-9, "lat_rad": cat["lat_rad"], "site": site, "err": e,
            "att_rad": att, "wall_s": wall, "samples": n}


def spectrum_summary(t_s: np.ndarray, x: np.ndarray) -> tuple[float, float, float, float]:
    """Largest spectral lines and the Schuler band of ``x`` (mean removed, no window).

    Returns the period of the largest line [s], of the largest line with a period
    below 12 h [s], the fraction of the variance in the band of periods 70-100 min (the
    Schuler line, split by the Foucault rate), and the power-weighted mean period in
    that band [s]. The 24 h span resolves lines 1/24 h apart (80, 84.7, 90 min near
    Schuler); the lowest line (24 h) also takes whatever is slower than the span.
    """
    x = x - x.mean()
    p = np.abs(np.fft.rfft(x)) ** 2
    f = np.fft.rfftfreq(len(x), d=t_s[1] - t_s[0])
    p, f = p[1:], f[1:]
    band = (f > 1.0 / (100 * 60.0)) & (f < 1.0 / (70 * 60.0))
    centroid = np.sum(p[band] / f[band]) / np.sum(p[band]) if np.any(band) else np.nan
    fast = f > 1.0 / (12 * 3600.0)
    return (1.0 / f[np.argmax(p)], 1.0 / f[fast][np.argmax(p[fast])],
            np.sum(p[band]) / np.sum(p), centroid)


def eq16(t_s: np.ndarray, lat_rad: float, eps_rad_s: float) -> np.ndarray:
    """Kim et al. (2018) eq. (16): latitude error [rad] from an east gyro bias."""
    w_ie = earth.OMEGA_IE
    w_s = 2.0 * np.pi / earth.schuler_period_s(lat_rad)
    return -eps_rad_s * (np.sin(w_ie * t_s) / w_ie
                         - np.sin(w_s * t_s) * np.cos(w_ie * np.sin(lat_rad) * t_s) / w_s)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="2 h instead of 24 h")
    args = ap.parse_args()
    hours = 2.0 if args.quick else 24.0
    print(f"INS accuracy, {hours:g} h at 100 Hz, outputs at 1 Hz\n")

    print("1. ideal (yuan16, no sensor error): the numerical floor")
    for frame in ("block", "vehicle"):
        r = run("ideal", hours, frame)
        rad = r["err"]["radial_error_m"]
        print(f"   nav_frame {frame:<7s}: horizontal error peak {np.max(rad):.3e} m, final "
              f"{rad[-1]:.3e} m; vehicle attitude error peak {np.max(r['att_rad']) / ARCSEC:.2e}"
              f" arcsec ({r['wall_s']:.1f} s wall, {r['samples'] / r['wall_s'] / 1e6:.2f} M "
              "samples/s incl. truth)")

    print("\n2. paper-fig2-fixed (no rotation, x gyro bias 0.01 deg/h) vs eq. (16)")
    for label, bias in (("IMU error model", None), ("bias added by hand", 0.01)):
        r = run("paper-fig2-fixed", hours, x_gyro_bias_deg_h=bias)
        t = r["t_s"]
        d_lat = r["lat_rad"] - r["site"].lat_rad
        ref = eq16(t, r["site"].lat_rad, 0.01 * DEG_H)
        peak = np.max(np.abs(ref))
        print(f"   {label:<19s}: peak dL {np.max(np.abs(d_lat)) / ARCSEC:8.3f} arcsec "
              f"(eq. 16: {peak / ARCSEC:8.3f}); max |sim - eq.16| = "
              f"{np.max(np.abs(d_lat - ref)) / peak * 100:.3f} % of the peak")
    print(f"   Schuler period {earth.schuler_period_s(r['site'].lat_rad) / 60:.2f} min")

    print("\n3. paper-fig2 (x gyro bias 0.01 deg/h) and paper-fig3 (Gsf_xz 5 arcsec), yuan16")
    peaks = {}
    for name in ("paper-fig2", "paper-fig3"):
        r = run(name, hours)
        lat_m = r["err"]["lat_error_m"]
        peaks[name] = np.max(np.abs(lat_m))
        line, fast, frac, centroid = spectrum_summary(r["t_s"], lat_m)
        print(f"   {name}: latitude error peak {peaks[name]:.4f} m, final {lat_m[-1]:+.4f} m, "
              f"radial peak {np.max(r['err']['radial_error_m']):.4f} m")
        print(f"      spectrum: largest line {line / 60:.1f} min, largest below 12 h "
              f"{fast / 60:.1f} min; Schuler band (70-100 min) {frac * 100:.0f} % of the "
              f"variance, centred on {centroid / 60:.1f} min")
    print(f"   peak ratio fig3 / fig2 = {peaks['paper-fig3'] / peaks['paper-fig2']:.1f} "
          "(paper: ~52 predicted, ~60 observed)")

    # outputs at 7 Hz: at 1 Hz the turn angles at the output stamps are multiples of
    # 12 deg, which every quantization step here divides: the attitude error would hide
    print("\n4. nav_frame vehicle (un-rotated increments) vs block, by encoder model "
          "(outputs at 7 Hz)")
    cases = [("exact", EncoderModel()),
             ("quantized 1 arcsec", EncoderModel(resolution_arcsec=1.0)),
             ("quantized 20 arcsec", EncoderModel(resolution_arcsec=20.0)),
             ("late 1 ms", EncoderModel(latency_s=0.001)),
             ("late 3 ms", EncoderModel(latency_s=0.003)),
             ("late 10 ms", EncoderModel(latency_s=0.010))]
    for name in ("ideal", "paper-fig3"):
        print(f"   {name}: peak radial error [m] of each frame, the largest position "
              "difference vehicle - block [m], peak vehicle attitude error [arcsec]")
        print(f"     {'encoder':<20s} {'block':>11s} {'vehicle':>11s} {'|veh - blk|':>11s}"
              f" {'att block':>10s} {'att veh':>10s}")
        for label, enc in cases:
            r = {fr: run(name, hours, fr, enc, output_rate_hz=7.0) for fr in ("block", "vehicle")}
            diff = np.hypot(r["vehicle"]["err"]["lat_error_m"] - r["block"]["err"]["lat_error_m"],
                            r["vehicle"]["err"]["lon_error_m"] - r["block"]["err"]["lon_error_m"])
            print(f"     {label:<20s} {np.max(r['block']['err']['radial_error_m']):11.4e}"
                  f" {np.max(r['vehicle']['err']['radial_error_m']):11.4e} {np.max(diff):11.3e}"
                  f" {np.max(r['block']['att_rad']) / ARCSEC:10.2f}"
                  f" {np.max(r['vehicle']['att_rad']) / ARCSEC:10.2f}")


if __name__ == "__main__":
    main()
