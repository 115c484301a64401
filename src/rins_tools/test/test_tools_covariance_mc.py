"""The INS's published covariance against a Monte Carlo of the full simulation (issue 15).

A gyro Gauss-Markov bias alone under yuan16 (the term the tracker used to carry in ENU,
overstating it by two orders of magnitude): 400 runs of the batch engine (truth, IMU
model with its own noise streams, strapdown, un-rotation), 1 h at 10 Hz, about 20 s of
CPU. The sample standard deviation of N = 400 gaussian draws has a relative standard
error of 1 / sqrt(2 N) = 3.5 %; asserted within 12 % (3.4 standard errors, two-sided
p = 7e-4 per comparison, 4 comparisons). The old ENU-frame propagation is 10-100 times
off, far outside. ``bench/bench_covariance.py`` runs every term, navgrade, 24 h.
"""
from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from rins_analytic.covariance import CovarianceTracker
from rins_common.units import NS
from rins_tools.batch import simulate
from rins_tools.scenario import load_scenario
from rins_tools.study.task import sample_at

RUNS = 400
SETS = ["imu.rate_hz=10", "imu.gyro.bias_instability_deg_h=0.005",
        "imu.gyro.bias_instability_tau_s=1200"]
AT_NS = np.array([1800, 3600]) * NS


@pytest.mark.timeout(600)
def test_gauss_markov_under_yuan16_matches_monte_carlo_of_the_simulation():
    north, east = [], []
    for seed in range(RUNS):
        r = simulate(load_scenario("ideal", [*SETS, f"imu.seed={seed}"], "1h"))
        e = r.errors
        north.append(sample_at(e.t_ns, e.lat_error_m, AT_NS))
        east.append(sample_at(e.t_ns, e.lon_error_m, AT_NS))
    sc = load_scenario("ideal", SETS, "1h")
    tracker = CovarianceTracker.from_scenario(sc)
    cov = tracker.position_covariances_enu(AT_NS)
    assert tracker.covariance_type == 2                   # DIAGONAL_KNOWN: exact
    assert_allclose(np.std(north, axis=0, ddof=1), np.sqrt(cov[:, 1, 1]), rtol=0.12)
    assert_allclose(np.std(east, axis=0, ddof=1), np.sqrt(cov[:, 0, 0]), rtol=0.12)
