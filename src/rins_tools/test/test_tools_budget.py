"""``./rins budget``: bad input, the outputs, and the allocation YAML checked by the linear
model with every term together and by a small Monte Carlo of the batch engine."""
from __future__ import annotations

import argparse
import json
from types import SimpleNamespace

import numpy as np
import pytest
import scipy.stats

from rins_analytic.budget import radial_quantile, without_random
from rins_analytic.covariance import CovarianceTracker
from rins_analytic.runner import run_linear_model
from rins_common.errors import UserError
from rins_tools import cli
from rins_tools.batch import simulate
from rins_tools.commands import budget
from rins_tools.scenario import from_dict, load_scenario
from rins_tools.study import run_seed

TARGET_M, P, DURATION = 500.0, 0.95, "30min"


def _args(*argv: str) -> argparse.Namespace:
    """The namespace ``./rins budget ARGV`` gives (the CLI's scenario options + ours)."""
    p = argparse.ArgumentParser()
    cli._add_scenario_options(p)
    budget.add_arguments(p)
    return p.parse_args(list(argv))


@pytest.mark.parametrize("target, match", [
    ("1", r"--target: '1' has no unit; expected a positive number with a unit: m, km, nmi"),
    ("3furlong", r"--target: unit 'furlong' of '3furlong' is not known; expected .* m, km, nmi"),
    ("-2km", r"--target: '-2km' is not a distance"),
    ("0nmi", r"--target: '0nmi' is not allowed")])
def test_bad_target(target, match):
    with pytest.raises(UserError, match=match):
        budget.cmd_budget(_args(f"--target={target}"))


def test_bad_confidence_and_term(tmp_path):
    with pytest.raises(UserError, match=r"--confidence: 'high' is not allowed; expected a "
                                         r"probability 0 < P < 1"):
        budget.cmd_budget(_args("--target", "1nmi", "--confidence", "high"))
    with pytest.raises(UserError, match=r"--terms: 'gyro.bias.w' is not a term of this "
                                         r"scenario's error set; allowed: gyro.bias.x"):
        budget.cmd_budget(_args("--scenario", "navgrade", "--set", "ins.alignment=truth",
                                "--duration", "10min", "--target",
                                "1nmi", "--terms", "gyro.bias.w", "--out",
                                str(tmp_path / "o")))


def test_empty_error_set(tmp_path):
    with pytest.raises(UserError, match=r"--scenario: its error set is empty"):
        budget.cmd_budget(_args("--scenario", "ideal", "--duration", "10min", "--target", "1nmi",
                                "--out", str(tmp_path / "o")))


def test_parse_distance():
    assert budget.parse_distance("1nmi") == 1852.0
    assert budget.parse_distance("2km") == 2000.0
    assert budget.parse_distance("500m") == 500.0


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("budget") / "out"
    js = out.parent / "budget.json"
    # the budget is of the navigation from the truth: navgrade's self-alignment off
    rc = budget.cmd_budget(_args("--scenario", "navgrade", "--set", "ins.alignment=truth",
                                 "--duration", DURATION, "--target",
                                 f"{TARGET_M:g}m", "--confidence", str(P), "--out", str(out),
                                 "--json", str(js)))
    assert rc == 0
    return out, json.loads(js.read_text())


def test_outputs(run):
    out, s = run
    assert {p.name for p in out.iterdir()} == {"budget.md", "budget.csv",
                                               "allocation-equal.yaml",
                                               "allocation-proportional.yaml"}
    assert s["mode"] == "budget" and s["target_m"] == TARGET_M
    assert s["total_m"]["peak"] > TARGET_M          # navgrade misses 500 m at 30 min
    peaks = [r["peak_m"] for r in s["terms"]]
    assert peaks == sorted(peaks, reverse=True) and s["terms"][0]["rank_peak"] == 1
    assert s["terms"][0]["term"] == "gyro.misalignment.xz"
    names = {r["term"] for r in s["terms"]}
    assert {"gyro.bias.x", "imu.gyro.arw_deg_rth", "imu.accel.vrw_ug_rthz"} <= names


def _linear_check(scenario) -> float:
    """Peak of |deterministic| + random P-quantile, every 10 s, each part from the model
    with every term together (run_linear_model; the tracker with every random term)."""
    lin = run_linear_model(SimpleNamespace(site=scenario.site, turntable=scenario.turntable,
                                           ins=scenario.ins, duration_s=scenario.duration_s,
                                           imu=without_random(scenario.imu)))
    t_ns = lin.t_ns[::10]
    tr = CovarianceTracker.from_scenario(scenario)
    q = radial_quantile(tr.position_covariances_enu(t_ns)[:, :2, :2], P)
    return float(np.max(lin.radial_m[::10] + q))


@pytest.mark.parametrize("mode", budget.MODES)
def test_allocation_meets_the_target_by_the_linear_model(run, mode):
    out, _ = run
    sc = load_scenario(str(out / f"allocation-{mode}.yaml"))
    assert sc.duration_s == 1800.0
    assert _linear_check(sc) <= TARGET_M


def test_allocation_meets_the_target_by_monte_carlo(run):
    """60 batch runs of the proportional allocation (seeds as ./rins montecarlo draws them):
    at the end and at the half-hour's worst time of the bound, the number of runs beyond
    the target is within the 99.9 % binomial bound for P(outside) <= 1 - P (mean 3 of 60;
    the bound allows 10), so the test fails by chance less than once in 1000."""
    out, _ = run
    sc = load_scenario(str(out / "allocation-proportional.yaml"))
    n = 60
    allowed = scipy.stats.binom.ppf(0.999, n, 1 - P)
    at_end, at_mid = [], []
    for i in range(n):
        data = dict(sc.values)
        data["imu"] = dict(data["imu"], seed=run_seed(1, i))
        e = simulate(from_dict("mc", data)).errors
        at_end.append(e.radial_error_m[-1])
        at_mid.append(e.radial_error_m[len(e.radial_error_m) // 2])
    assert sum(r > TARGET_M for r in at_end) <= allowed
    assert sum(r > TARGET_M for r in at_mid) <= allowed
    # not vacuous: the runs' 95th percentile at the end is of the target's order (341 m
    # of 500 m here; the bound is conservative by the triangle inequality)
    assert np.quantile(at_end, P) > 0.25 * TARGET_M
