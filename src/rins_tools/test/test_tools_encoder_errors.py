"""Encoder angle errors through the batch engine: attitude output only (issue 14).

The INS navigates the block from its own increments (``ins.nav_frame: block``) and knows
the gimbal is at its index zero at t = 0, so an encoder's scale and harmonic errors reach
the position only through the turn-boundary term of the coning/sculling correction (which
takes the gimbal's rotation over a sample from the encoders), and the reported vehicle
attitude is off by minus the first-order rotation ``attitude_error_vehicle`` of the angle
errors (the linear model of the term).
"""
from __future__ import annotations

import numpy as np
from numpy.testing import assert_allclose

from rins_tools.batch import simulate
from rins_tools.scenario import load_scenario
from rins_turntable.encoder import attitude_error_vehicle

KEEP = ("lat_error_m", "lon_error_m", "roll_error_rad", "pitch_error_rad", "heading_error_rad")
ENC = ["turntable.encoder.outer.scale_ppm=40", "turntable.encoder.outer.harmonic1_arcsec=20",
       "turntable.encoder.inner.scale_ppm=-30",
       "turntable.encoder.inner.harmonic2_arcsec=12", "ins.output_rate_hz=5"]


def test_encoder_errors_move_the_attitude_output_only():
    base = simulate(load_scenario("ideal", ["ins.output_rate_hz=5"], "720s"), keep=KEEP)
    sc = load_scenario("ideal", ENC, "720s")
    got = simulate(sc, keep=KEEP)
    # 20 arcsec of initial attitude error would navigate to ~230 m in these 12 min; the
    # turn-boundary term is (scale error ~4e-5) x (a term of the floor's size, < 1 mm)
    for key in ("lat_error_m", "lon_error_m"):
        d = getattr(got.errors, key) - getattr(base.errors, key)
        assert np.max(np.abs(d)) < 1e-3, key
    sched, enc = sc.turntable.schedule(), sc.turntable.encoder_model()
    true, read = sched.state(got.t_ns), enc.read(sched, got.t_ns)
    delta_v = attitude_error_vehicle(true.angles_rad, read.angles_rad - true.angles_rad)
    # the vehicle sits level heading east (x east, y north, z up): roll about x, pitch
    # about y, yaw about z (rins_ins.outputs' roll, pitch, heading angles): the INS's
    # attitude is off by -delta_v
    predicted = -delta_v
    sim = np.stack([got.errors.roll_error_rad - base.errors.roll_error_rad,
                    got.errors.pitch_error_rad - base.errors.pitch_error_rad,
                    got.errors.heading_error_rad - base.errors.heading_error_rad], axis=-1)
    peak = np.max(np.abs(predicted), axis=0)
    assert np.all(peak > 1e-5)   # tens of arcsec: not vacuous
    # linear vs simulated within 1 % of each axis' peak (the issue's figure); the
    # neglected second-order terms are below |da|^2 ~ 1e-8 rad, 0.1 % of the peak
    assert_allclose(sim, predicted, rtol=0, atol=0.01 * peak.min())

