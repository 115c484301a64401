"""Gimbal and installation geometry errors, 24 h (issue 14): simulation vs linear model.

For each term alone (``turntable.geometry.nonorthogonality_arcsec``,
``turntable.geometry.base_misalignment_arcsec``, ``imu.mounting_misalignment_arcsec``, and
the encoders' deterministic angle errors ``turntable.encoder.<joint>.*``) on the
``ideal`` scenario, with ``yuan16`` and with the gimbal held (``turntable.sequence: none``):

* the peak of the linear model's vehicle attitude error (``rins_analytic.runner.
  attitude_error_vehicle``: block error plus the geometry term of
  ``rins_kinematics.installation``) per axis, arcsec;
* the largest deviation of the simulated roll/pitch/heading error from it, in % of the peak
  (target: < 1 %);
* the largest change of the horizontal position error the term makes against the ideal run
  of the same sequence, m (block navigation: at the floor);
* the CPU seconds of the simulation.

    .venv/bin/python bench/bench_installation.py [--hours 24]
"""
from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from rins_analytic.runner import attitude_error_vehicle, run_linear_model
from rins_common.units import ARCSEC
from rins_tools.batch import simulate
from rins_tools.scenario import load_scenario

TERMS = {
    "nonorthogonality 30\"": ["turntable.geometry.nonorthogonality_arcsec=30"],
    "base [10,-20,15]\"": ["turntable.geometry.base_misalignment_arcsec=[10,-20,15]"],
    "mounting [25,-12,40]\"": ["imu.mounting_misalignment_arcsec=[25,-12,40]"],
    "encoder outer 40 ppm, 20\" once/rev": ["turntable.encoder.outer.scale_ppm=40",
                                            "turntable.encoder.outer.harmonic1_arcsec=20"],
    "encoder inner 15\" twice/rev at 30 deg": ["turntable.encoder.inner.harmonic2_arcsec=15",
                                               "turntable.encoder.inner.harmonic2_phase_deg=30"],
}
KEEP = ("lat_error_m", "lon_error_m", "roll_error_rad", "pitch_error_rad", "heading_error_rad")


def _attitude(errors) -> np.ndarray:
    return np.stack([errors.roll_error_rad, errors.pitch_error_rad,
                     errors.heading_error_rad], axis=-1)


def row(sets: list[str], sequence: str, duration: str, base) -> str:
    """One line of figures for a term and a sequence against its ideal run ``base``."""
    opts = sets + ["ins.output_rate_hz=1", f"turntable.sequence={sequence}"]
    sc = load_scenario("ideal", opts, duration)
    t0 = time.process_time()
    got = simulate(sc, keep=KEEP)
    cpu = time.process_time() - t0
    lm = run_linear_model(sc)
    lin = attitude_error_vehicle(sc, lm)[1:]
    rows = np.searchsorted(got.t_ns, lm.t_ns[1:])
    if not np.array_equal(got.t_ns[rows], lm.t_ns[1:]):
        raise SystemExit("output stamps and the linear model's grid differ")
    sim = _attitude(got.errors)[rows]
    peak = np.max(np.abs(lin), axis=0)
    top = float(np.max(peak))
    dev = 100.0 * float(np.max(np.abs(sim - lin))) / top if top else 0.0
    dpos = max(float(np.max(np.abs(getattr(got.errors, k) - getattr(base.errors, k))))
               for k in ("lat_error_m", "lon_error_m"))
    peaks = ", ".join(f"{p / ARCSEC:6.2f}" for p in peak)
    return f"  {sequence:7s} peak [{peaks}]\"  sim-lin {dev:6.3f} %  dpos {dpos:8.1e} m  " \
           f"CPU {cpu:5.1f} s"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=24.0)
    args = ap.parse_args(argv)
    duration = f"{args.hours * 3600.0:g}s"
    print(f"ideal scenario, {args.hours:g} h, 1 Hz outputs; attitude error peaks per axis "
          "(roll, pitch, heading); sim-lin in % of the largest peak")
    bases = {}
    for seq in ("yuan16", "none"):
        bases[seq] = simulate(load_scenario("ideal", ["ins.output_rate_hz=1",
                                                      f"turntable.sequence={seq}"], duration),
                              keep=KEEP)
        floor = float(np.max(np.hypot(bases[seq].errors.lat_error_m,
                                      bases[seq].errors.lon_error_m)))
        print(f"ideal {seq}: position floor {floor:.2e} m")
    for name, sets in TERMS.items():
        print(name)
        for seq in ("yuan16", "none"):
            print(row(sets, seq, duration, bases[seq]))
            sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
