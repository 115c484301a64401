"""The sequence search (rins_analytic.optimize): the assembled cost against the per-unit
responses of the built-in schedules, the candidates close the cycle, bad search spaces."""
from __future__ import annotations

import numpy as np
import pytest

from rins_analytic import optimize as op
from rins_analytic import schemes as sc
from rins_common.errors import UserError
from rins_common.site import Site
from rins_common.units import HOUR
from rins_imu_sim.config import ImuConfig
from rins_kinematics.schedule import builtin, loads

SITE = Site(latitude_deg=36.0, longitude_deg=127.0, height_m=0.0)
IMU = ImuConfig.from_dict({
    "rate_hz": 100.0,
    "gyro": {"bias_deg_h": [0.003, -0.002, 0.0025], "scale_factor_ppm": [3.0, -2.0, 4.0],
             "misalignment_arcsec": {"xy": 3.0, "xz": -4.0, "yx": 2.0, "yz": 5.0, "zx": -3.0,
                                     "zy": 2.0},
             "dynamic_misalignment_arcsec_per_deg_s": {"xy": 0.01, "xz": 0.02, "yx": -0.01,
                                                       "yz": -0.02, "zx": 0.01, "zy": 0.01}},
    "accel": {"bias_ug": [30.0, -20.0, 25.0], "scale_factor_ppm": [40.0, -30.0, 50.0]}})
SPAN = 12 * HOUR


@pytest.fixture(scope="module")
def cost():
    return op.CostModel(SITE, op.deterministic_set(IMU), SPAN)


@pytest.mark.parametrize("name", ["yuan16", "yuan16-improved", "dual8"])
def test_cost_equals_the_unit_responses(cost, name):
    """The cycle assembled from the 4 stop and 16 turn primitives gives the same peak as
    the per-unit responses of the built-in schedule (its own truth and inputs, every term a
    column, summed with the values) on the same 1 s grid: the same linear model on the same
    inputs, so to rounding (1e-9 relative)."""
    terms = [t for t in sc.TERMS if t.value_of(IMU) != 0.0]
    r = sc.unit_responses(builtin(name), SITE, terms, SPAN, history_every_s=1.0)
    c = np.array([t.value_of(IMU) / t.unit for t in terms])
    ref = np.hypot(r.north_m @ c, r.east_m @ c).max()
    got = cost.peaks(op.moves_of(builtin(name))[None], 30, 15)[0]
    assert got == pytest.approx(ref, rel=1e-9)


def test_candidates_close_the_cycle_and_round_trip():
    rng = np.random.default_rng(1)
    for mv in list(op.random_closed(rng, 20, 12)) + list(op.random_closed(rng, 5, 2)):
        s = op.schedule_of(mv, 10, 15)           # Schedule() refuses an open cycle
        assert np.array_equal(op.moves_of(s), mv)
        assert loads(s.to_yaml()) == s
    for mv in op.mutate(rng, op.moves_of(builtin("yuan16")), 30):
        op.schedule_of(mv, 30, 15)


def test_search_improves_on_its_start(cost):
    start = [op.Best(op.moves_of(builtin("yuan16")), 30, 15,
                     float(cost.peaks(op.moves_of(builtin("yuan16"))[None], 30, 15)[0]))]
    best, stats = op.search(cost, (16, 16), [30], [15], 2.0, start=start)
    assert best.peak_m < start[0].peak_m
    assert best.peak_m == pytest.approx(cost.peaks(best.moves[None], 30, 15)[0], rel=1e-12)
    assert stats["evaluations"] >= 64


@pytest.mark.parametrize("text, match", [
    ("3", r"--steps: '3' cannot close a cycle; allowed: a range holding an even number >= 2"),
    ("5-5", r"--steps: '5-5' cannot close a cycle"),
    ("x", r"--steps: 'x' is not allowed; expected N or LO-HI"),
    ("9-4", r"--steps: '9-4' is not allowed")])
def test_bad_steps(text, match):
    with pytest.raises(UserError, match=match):
        op.parse_steps(text)
    assert op.parse_steps("4-16") == (4, 16) and op.parse_steps("8") == (8, 8)


def test_search_result_does_not_depend_on_the_order_of_cells():
    """The search's tasks depend on the seed, their place and their cell's previous best
    only: an executor that runs the cells one after the other, last cell first (as a
    cluster might), gives the round-robin in-process result exactly, with a candidate
    budget."""
    cost = op.CostModel(SITE, op.deterministic_set(IMU), 1800.0)

    def by_cell_reversed(cost, visits, best_of, stop):
        todo = list(visits)
        for v in sorted(todo, key=lambda v: (-v.cell_index, v.visit)):
            best_of[v.cell_index] = op.run_visit(cost, v, best_of.get(v.cell_index))
        return len(todo)

    kw = dict(steps=(4, 6), stops_s=[10, 30], turns_s=[15], time_limit_s=float("inf"),
              candidates=9 * op.BATCH * op.ROUNDS)
    a, sa = op.search(cost, seed=3, **kw)
    b, sb = op.search(cost, seed=3, executor=by_cell_reversed, **kw)
    assert sa["cells"] == 4 and sa["tasks"] == sb["tasks"] == 9
    assert sa["stopped_by"] == "candidates" and sa["evaluations"] == 9 * 256
    assert (a.stop_s, a.turn_s, a.peak_m) == (b.stop_s, b.turn_s, b.peak_m)
    assert np.array_equal(a.moves, b.moves)
    v = next(op.plan_visits(op.search_cells((4, 6), [10, 30], [15]), 3))
    assert op.run_visit(cost, v, None).peak_m == op.run_visit(cost, v, None).peak_m
