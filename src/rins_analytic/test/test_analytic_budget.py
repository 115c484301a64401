"""The error budget (rins_analytic.budget): the radial quantile against closed forms and
sampling, the superposition against the linear model with every term together, the
per-term covariances against the tracker with every term together, the allocations."""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
import scipy.stats

from rins_analytic import budget as bd
from rins_analytic.covariance import CovarianceTracker
from rins_analytic.runner import run_linear_model
from rins_common.errors import UserError
from rins_common.site import Site
from rins_common.units import HOUR
from rins_imu_sim.config import ImuConfig
from rins_turntable.config import TurntableConfig

SITE = Site(latitude_deg=36.0, longitude_deg=127.0, height_m=0.0)
INS = SimpleNamespace(vertical="hold", initial_attitude_error_arcsec=(0.0, 0.0, 0.0),
                      initial_velocity_error_m_s=(0.0, 0.0, 0.0),
                      initial_position_error_m=(0.0, 0.0, 0.0))
IMU = {"rate_hz": 100.0, "seed": 3,
       "gyro": {"bias_deg_h": [0.003, -0.002, 0.0025], "bias_sigma_deg_h": 0.001,
                "misalignment_arcsec": {"xy": 0, "xz": -4.0, "yx": 2.0, "yz": 0, "zx": 0,
                                        "zy": 0},
                "misalignment_sigma_arcsec": 1.0, "arw_deg_rth": 0.0007},
       "accel": {"bias_ug": [30.0, -20.0, 25.0], "vrw_ug_rthz": 5.0,
                 "bias_instability_ug": 2.0}}
DURATION = 2 * HOUR


def _scenario(imu: dict = IMU, sequence: str = "yuan16"):
    return SimpleNamespace(site=SITE, turntable=TurntableConfig.from_dict({"sequence": sequence}),
                           imu=ImuConfig.from_dict(imu), ins=INS, duration_s=DURATION)


@pytest.fixture(scope="module")
def budget():
    return bd.compute_budget(_scenario(), DURATION)


@pytest.mark.parametrize("p", [0.5, 0.95, 0.99])
def test_radial_quantile_closed_forms(p):
    """Circular: Rayleigh sigma sqrt(-2 ln(1-P)); degenerate (one axis): the 1-D two-sided
    normal quantile. The table interpolates in s2/s1 only, so both ends are exact to the
    root finder's 1e-12."""
    circ = bd.radial_quantile(np.diag([4.0, 4.0]), p)
    assert circ == pytest.approx(2.0 * math.sqrt(-2 * math.log1p(-p)), rel=1e-9)
    line = bd.radial_quantile(np.diag([9.0, 0.0]), p)
    assert line == pytest.approx(3.0 * scipy.stats.norm.ppf((1 + p) / 2), rel=1e-9)


def test_radial_quantile_by_sampling():
    """An elliptical, correlated covariance: the fraction of 400 000 samples inside the
    quantile is P within 5 binomial standard deviations (sqrt(P(1-P)/N) = 3.4e-4)."""
    cov = np.array([[9.0, 2.5], [2.5, 2.0]])
    p, n = 0.95, 400_000
    q = bd.radial_quantile(cov, p)
    x = np.random.default_rng(7).multivariate_normal([0, 0], cov, size=n)
    inside = np.mean(np.hypot(x[:, 0], x[:, 1]) <= q)
    assert abs(inside - p) < 5 * math.sqrt(p * (1 - p) / n)


def test_superposition_equals_the_linear_model(budget):
    """The per-unit responses times the values, summed with signs, equal the linear model
    run with every deterministic term together (run_linear_model, one input): the only
    difference is the dropped products of two coefficients (ppm x arcsec, < 1e-6 here)."""
    lin = run_linear_model(SimpleNamespace(**{**vars(_scenario()),
                                              "imu": bd.without_random(_scenario().imu)}),
                           DURATION)
    sup = budget.det_ne_m.sum(axis=1)
    ref = np.stack([lin.north_m, lin.east_m], axis=-1)[::60][:len(sup)]
    assert np.max(np.abs(sup - ref)) < 1e-6 * np.max(np.abs(ref))
    assert np.max(np.hypot(*budget.other_ne_m.T)) < 1e-6 * np.max(np.abs(ref))
    assert [t.name for t in budget.det_terms] == [
        "gyro.bias.x", "gyro.bias.y", "gyro.bias.z", "gyro.misalignment.xz",
        "gyro.misalignment.yx", "accel.bias.x", "accel.bias.y", "accel.bias.z"]


def test_random_terms_add_to_the_tracker(budget):
    """Each random term alone, summed, is the tracker with every random term together
    (independent terms: covariances add; the tracker is linear in each variance)."""
    assert [r.name for r in budget.rand_terms] == [
        "imu.gyro.bias_sigma_deg_h", "imu.gyro.misalignment_sigma_arcsec",
        "imu.gyro.arw_deg_rth", "imu.accel.vrw_ug_rthz", "imu.accel.bias_instability_ug"]
    sc = _scenario()
    tr = CovarianceTracker(sc.turntable.schedule(), SITE, sc.imu, "hold")
    ref = tr.position_covariances_enu(np.round(budget.t_s * 1e9).astype(np.int64))[:, :2, :2]
    got = budget.rand_cov_m2.sum(axis=1)
    assert np.max(np.abs(got - ref)) < 1e-9 * np.max(np.abs(ref))


@pytest.mark.parametrize("mode", ["equal", "proportional"])
def test_allocation_meets_the_target(budget, mode):
    """The allocated values, recomputed from scratch (a new budget of the scenario with
    them), give a peak total (combined deterministic + random P-quantile) within the
    target; the bound is at target (1 - GRID_MARGIN)."""
    p, target = 0.95, 400.0
    a = bd.allocate(budget, target, p, mode)
    assert a.bound_peak_m == pytest.approx(target * (1 - bd.GRID_MARGIN), rel=1e-6)
    imu = {**IMU, "gyro": dict(IMU["gyro"]), "accel": dict(IMU["accel"])}
    for t, v in zip(budget.det_terms, a.det_values):
        sec = imu[t.sensor]
        if t.component in ("x", "y", "z"):
            sec[t.key] = [v if "xyz"[i] == t.component else sec[t.key][i] for i in range(3)]
        else:
            sec[t.key] = {**sec[t.key], t.component: v}
    for r, v in zip(budget.rand_terms, a.rand_values):
        imu[r.sensor][r.key] = v
    c = bd.contributions(bd.compute_budget(_scenario(imu), DURATION), p)
    assert c.total_m.max() <= target
    if mode == "proportional":
        assert np.allclose(a.det_scale, a.det_scale[0]) and np.allclose(a.rand_scale,
                                                                          a.det_scale[0])
    else:   # equal: every term the same peak share, unless capped
        c0 = bd.contributions(budget, p)
        share = np.concatenate([a.det_scale * c0.det_peak_m, a.rand_scale * c0.rand_peak_m])
        capped = np.concatenate([a.det_scale, a.rand_scale]) >= bd.MAX_SCALE
        assert np.allclose(share[~capped], share[~capped][0], rtol=1e-9)


def test_bad_input():
    with pytest.raises(UserError, match=r"--terms: 'gyro.bias.w' is not a term .* allowed: "
                                         r"gyro.bias.x"):
        bd.select(_scenario().imu, ["gyro.bias.w"])
    with pytest.raises(UserError, match=r"--confidence: 1.5 is not allowed; expected a "
                                         r"probability"):
        bd.check_confidence(1.5)
