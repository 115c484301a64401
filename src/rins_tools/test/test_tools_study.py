"""Monte Carlo studies and sweeps (rins_tools.study): seeds, grids, statistics, the
output directory, resume, failures, and small whole studies on the embedded cluster."""
from __future__ import annotations

import argparse
import io
import json

import numpy as np
import pyarrow.parquet as pq
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from rins_common.errors import UserError
from rins_tools.batch import simulate
from rins_tools.scenario import load_scenario
from rins_tools.study import build_definition, checkpoints_s, run_seed, run_study
from rins_tools.study.definition import (
    expand_grid,
    parse_varies,
    resolved_values,
    series_times_s,
    split_top_level,
)
from rins_tools.study.progress import RunProgress
from rins_tools.study.stats import checkpoint_statistics
from rins_tools.study.task import covariance_task, run_task, sample_at, scenario_for_run

#: A small, fast study: every error term and noise of navgrade, 10 min at 10 Hz.
SCENARIO = "navgrade"
SETS = ["imu.rate_hz=10", "ins.alignment=truth"]    # 10 min: no room for navgrade's alignment
DURATION = "600"
CONTRACT_KEYS = ("scenario", "mode", "runs", "runs_failed", "duration_s", "seed",
                 "checkpoints_s", "radial_error_m", "north_error_sigma_m", "east_error_sigma_m",
                 "covariance_sigma_north_m", "covariance_sigma_east_m", "engine", "wall_s")


def montecarlo(runs: int = 4, seed: int | None = 7, sets=(), duration=DURATION):
    return build_definition("montecarlo", SCENARIO, SETS + list(sets), duration, [], runs, seed)


def quiet() -> io.StringIO:
    return io.StringIO()


def table(path) -> dict[str, np.ndarray]:
    """A Parquet directory as numpy columns, sorted by (point, run[, t_s])."""
    t = pq.read_table(path)
    keys = [k for k in ("point", "run", "t_s") if k in t.column_names]
    t = t.sort_by([(k, "ascending") for k in keys])
    return {k: np.asarray(v) for k, v in t.to_pydict().items()}


# -- seeds ------------------------------------------------------------------------------
def test_run_seeds_are_numpys_spawned_children_and_independent_of_order():
    children = np.random.SeedSequence(12345).spawn(6)
    want = [int(c.generate_state(1, np.uint64)[0] >> np.uint64(1)) for c in children]
    assert [run_seed(12345, i) for i in range(6)] == want
    assert [run_seed(12345, i) for i in reversed(range(6))] == want[::-1]
    assert len(set(want)) == 6 and all(0 <= s < 2**63 for s in want)
    assert run_seed(12346, 0) != run_seed(12345, 0)
    with pytest.raises(ValueError):
        run_seed(-1, 0)


def test_a_run_is_the_batch_engine_with_its_seed():
    d = montecarlo(runs=3)
    spec = list(d.run_specs(d.points[0]))[2]
    assert spec.seed == run_seed(7, 2)
    # the worker's scenario (rebuilt from the resolved keys) is the scenario with that seed
    direct = simulate(load_scenario(SCENARIO, SETS + [f"imu.seed={spec.seed}"], DURATION))
    via = simulate(scenario_for_run(spec))
    assert_array_equal(via.errors.radial_error_m, direct.errors.radial_error_m)
    result = run_task(spec)
    assert result.ok and result.seed == spec.seed
    at = np.asarray(spec.series_t_ns)
    assert_array_equal(result.series["north_error_m"],
                       sample_at(direct.t_ns, direct.errors.lat_error_m, at))
    assert result.metrics["radial_error_final_m"] == direct.errors.radial_error_m[-1]


def test_sample_at_takes_the_last_stamp_at_or_before():
    t = np.array([10, 20, 30])
    v = np.array([1.0, 2.0, 3.0])
    assert_array_equal(sample_at(t, v, np.array([5, 10, 25, 30, 99])), [np.nan, 1, 2, 3, 3])


# -- definition -------------------------------------------------------------------------
def test_checkpoints_are_the_grid_within_the_duration_plus_the_end():
    assert checkpoints_s(600.0) == [600.0]
    assert checkpoints_s(86400.0) == [3600.0, 21600.0, 86400.0]
    assert checkpoints_s(100000.0) == [3600.0, 21600.0, 86400.0, 100000.0]
    assert checkpoints_s(14 * 86400.0)[-3:] == [259200.0, 604800.0, 1209600.0]
    t = series_times_s(86400.0)
    assert set(checkpoints_s(86400.0)) <= set(t) and t == sorted(t) and t[-1] == 86400.0
    assert all(float(x).is_integer() for x in t) and 190 <= len(t) <= 210


def test_vary_values_split_at_top_level_commas_only():
    assert split_top_level("10,30, 60") == ["10", "30", "60"]
    assert split_top_level("[0.01,0,0],[0,0.01,0]") == ["[0.01,0,0]", "[0,0.01,0]"]
    assert split_top_level("{xy: 1, xz: 2},'a,b',\"c,d\"") == ["{xy: 1, xz: 2}", "'a,b'", '"c,d"']
    (v,) = parse_varies(["imu.gyro.bias_deg_h=[0.01,0,0],[0,0.01,0]"])
    assert v.key == "imu.gyro.bias_deg_h" and v.values == ([0.01, 0, 0], [0, 0.01, 0])
    (v,) = parse_varies(["imu.gyro.misalignment_arcsec.xz=1,5"])
    assert v.values == (1, 5)


@pytest.mark.parametrize("item, words", [
    ("imu.gyro.no_such_key=1,2", ["unknown scenario key", "imu.gyro.no_such_key"]),
    ("imu.gyro=1", ["section"]),
    ("turntable.stop_s", ["KEY=V1,V2"]),
    ("turntable.stop_s=10,,30", ["empty value"]),
    ("imu.seed=1,2", ["--seed"]),
])
def test_bad_vary_is_bad_input(item, words):
    with pytest.raises(UserError) as err:
        parse_varies([item])
    assert all(w in str(err.value) for w in words), str(err.value)


def test_a_key_varied_twice_is_bad_input():
    with pytest.raises(UserError, match="more than once"):
        parse_varies(["turntable.stop_s=10", "turntable.stop_s=20"])


def test_grid_is_the_product_first_key_slowest():
    varies = parse_varies(["turntable.stop_s=10,30", "imu.gyro.arw_deg_rth=0,0.001,0.002"])
    grid = expand_grid(varies)
    assert len(grid) == 6
    assert [(p[0][2], p[1][2]) for p in grid] == [(10, 0), (10, 0.001), (10, 0.002),
                                                  (30, 0), (30, 0.001), (30, 0.002)]
    assert expand_grid([]) == [[]]


def test_definition_validates_every_point_and_marks_bad_ones():
    d = build_definition("sweep", SCENARIO, SETS, DURATION,
                         ["turntable.rate_deg_s=12,-5", "ins.output_rate_hz=1,2"], 2, None)
    assert len(d.points) == 4 and d.seed == 1          # navgrade's imu.seed
    bad = [p for p in d.points if p.error]
    assert [p.set_values["turntable.rate_deg_s"] for p in bad] == [-5, -5]
    assert "turntable.rate_deg_s" in bad[0].error and "-5" in bad[0].error
    good = d.points[1]
    assert good.scenario.ins.output_rate_hz == 2.0 and good.scenario.turntable.rate_deg_s == 12
    with pytest.raises(UserError, match="--runs"):
        build_definition("montecarlo", SCENARIO, SETS, DURATION, [], 0, None)
    with pytest.raises(UserError, match="--duration"):
        build_definition("sweep", SCENARIO, SETS, DURATION, ["duration_s=60,120"], 1, None)
    with pytest.raises(UserError, match="unknown scenario key"):    # before anything runs
        build_definition("sweep", SCENARIO, SETS, DURATION, ["no.such=1"], 1, None)


def test_identity_ignores_runs_but_not_what_decides_a_run():
    a = montecarlo(runs=3).identity()
    assert a == montecarlo(runs=5).identity()
    assert a != montecarlo(runs=3, seed=8).identity()
    assert a != montecarlo(runs=3, sets=["imu.gyro.arw_deg_rth=0.001"]).identity()
    assert "seed" not in resolved_values(montecarlo().points[0].scenario)["imu"]


# -- statistics -------------------------------------------------------------------------
def test_checkpoint_statistics_by_hand():
    north = np.array([[1.0, -2.0], [3.0, 0.0], [-1.0, 2.0], [5.0, 4.0]])
    east = np.array([[0.0, 1.0], [0.0, 1.0], [0.0, 1.0], [4.0, -3.0]])
    radial = np.hypot(north, east)
    s = checkpoint_statistics(north, east, radial)
    r0 = sorted(radial[:, 0])                          # 1, 1, 3, sqrt(41)
    assert_allclose(s["radial_error_m"]["p50"][0], (r0[1] + r0[2]) / 2)
    # numpy's default percentile: position 0.95 * (n - 1) = 2.85 between order statistics
    assert_allclose(s["radial_error_m"]["p95"][0], r0[2] + 0.85 * (r0[3] - r0[2]))
    assert s["radial_error_m"]["max"] == [max(radial[:, 0]), max(radial[:, 1])]
    mean = north[:, 0].mean()
    assert_allclose(s["north_error_sigma_m"][0], np.sqrt(((north[:, 0] - mean) ** 2).sum() / 3))
    assert_allclose(s["east_error_sigma_m"][1], np.std(east[:, 1], ddof=1))
    one = checkpoint_statistics(north[:1], east[:1], radial[:1])
    assert one["north_error_sigma_m"] == [None, None] and one["radial_error_m"]["max"][0] == 1.0
    none = checkpoint_statistics(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2)))
    assert none["radial_error_m"]["p50"] == [None, None]


def test_progress_over_runs_logs_every_tenth_with_an_eta():
    now = [0.0]
    out = io.StringIO()
    p = RunProgress("montecarlo x", 20, done=0, stream=out, tty=False, clock=lambda: now[0])
    for _ in range(20):
        now[0] += 0.5
        p.update(1)
    lines = out.getvalue().splitlines()
    assert len(lines) == 10 and "2/20 runs" in lines[0] and "ETA 9s" in lines[0]
    assert "20/20 runs" in lines[-1] and "2.00 runs/s" in lines[-1]


# -- whole studies on the embedded cluster ----------------------------------------------
@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """A 4-run Monte Carlo study on 2 embedded workers, written to a directory."""
    out = tmp_path_factory.mktemp("mc") / "study"
    d = montecarlo(runs=4)
    outcome = run_study(d, workers=2, out=out, stream=quiet())
    return d, outcome, out


def test_summary_has_the_contract_keys_and_the_hand_computed_values(study):
    d, outcome, out = study
    s = outcome.summary
    assert tuple(s)[:len(CONTRACT_KEYS)] == CONTRACT_KEYS
    assert s["mode"] == "montecarlo" and s["runs"] == 4 and s["runs_failed"] == 0
    assert s["seed"] == 7 and s["checkpoints_s"] == [600.0] and s["duration_s"] == 600.0
    assert s["engine"] == {"scheduler": "local", "workers": 2}
    assert json.loads((out / "summary.json").read_text()) == s
    # by hand from the Parquet tables
    series = table(out / "series")
    cp = series["checkpoint"]
    assert list(series["run"][cp]) == [0, 1, 2, 3] and list(series["t_s"][cp]) == [600.0] * 4
    radial = series["radial_error_m"][cp]
    assert_allclose(s["radial_error_m"]["p50"], [np.percentile(radial, 50)])
    assert_allclose(s["radial_error_m"]["p95"], [np.percentile(radial, 95)])
    assert s["radial_error_m"]["max"] == [radial.max()]
    assert_allclose(s["north_error_sigma_m"], [np.std(series["north_error_m"][cp], ddof=1)],
                    rtol=1e-14)
    assert_allclose(s["east_error_sigma_m"], [np.std(series["east_error_m"][cp], ddof=1)],
                    rtol=1e-14)
    # the INS's own covariance, as its tracker gives it
    spec = next(d.run_specs(d.points[0]))
    cov = covariance_task(0, spec.name, spec.values, spec.series_t_ns)
    assert s["covariance_sigma_north_m"] == [cov["sigma_north_m"][-1]]
    assert s["covariance_sigma_east_m"] == [cov["sigma_east_m"][-1]]
    assert 0 < s["covariance_sigma_north_m"][0] < 1e3


def test_runs_table_records_each_seed_and_equals_the_run_in_this_process(study):
    d, _, out = study
    runs = table(out / "runs")
    assert list(runs["seed"]) == [run_seed(7, i) for i in range(4)] and runs["ok"].all()
    # run 3 computed here, alone, gives what a worker computed in the study
    spec = list(d.run_specs(d.points[0]))[3]
    mine = run_task(spec)
    theirs = pq.read_table(out / "series" / "p0000-r000003.parquet").to_pydict()
    assert_array_equal(theirs["radial_error_m"], mine.series["radial_error_m"])
    assert runs["radial_error_final_m"][3] == mine.metrics["radial_error_final_m"]
    assert (out / "radial-bands.png").stat().st_size > 0
    assert (out / "final-radial-histogram.png").stat().st_size > 0


def test_resume_skips_finished_runs_and_refuses_another_definition(study, tmp_path):
    d, outcome, out = study
    import shutil
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    for name in ("p0000-r000001.parquet", "p0000-r000002.parquet"):   # "interrupted"
        (copy / "runs" / name).unlink()
    kept = {f.name: f.stat().st_mtime_ns for f in (copy / "runs").iterdir()}
    log = io.StringIO()
    again = run_study(montecarlo(runs=4), workers=1, out=copy, resume=True, stream=log)
    assert "2/4 runs" in log.getvalue().splitlines()[0]          # two were already done
    assert {f.name: f.stat().st_mtime_ns for f in (copy / "runs").iterdir()
            if f.name in kept} == kept                             # not run again
    for key in ("radial_error_m", "north_error_sigma_m", "east_error_sigma_m",
                "covariance_sigma_north_m"):
        assert again.summary[key] == outcome.summary[key]
    with pytest.raises(UserError, match="imu.gyro.arw_deg_rth"):
        run_study(montecarlo(runs=4, sets=["imu.gyro.arw_deg_rth=0.001"]), out=copy,
                  resume=True, stream=quiet())
    with pytest.raises(UserError, match="seed"):
        run_study(montecarlo(runs=4, seed=8), out=copy, resume=True, stream=quiet())
    with pytest.raises(UserError, match="--resume"):               # not without --resume
        run_study(montecarlo(runs=4), out=copy, stream=quiet())


def test_a_sweep_with_a_bad_point_fails_only_its_runs(tmp_path):
    d = build_definition("sweep", SCENARIO, SETS, "300", ["turntable.rate_deg_s=12,-5,20"], 2, 3)
    log = io.StringIO()
    s = run_study(d, workers=2, out=tmp_path / "sw", stream=log).summary
    assert s["mode"] == "sweep" and s["runs_failed"] == 2 and len(s["points"]) == 3
    assert s["vary"] == {"turntable.rate_deg_s": [12, -5, 20]}
    ok1, bad, ok2 = s["points"]
    assert bad["set"] == {"turntable.rate_deg_s": -5} and bad["runs_failed"] == 2
    assert "turntable.rate_deg_s" in bad["failures"][0]["reason"]
    assert bad["radial_error_m"]["p50"] == [None]
    assert ok1["runs_failed"] == 0 and ok1["radial_error_m"]["p50"][0] > 0
    assert ok1["radial_error_m"] != ok2["radial_error_m"]
    runs = table(tmp_path / "sw" / "runs")
    failed = ~runs["ok"]
    assert failed.sum() == 2 and set(runs["point"][failed]) == {1}
    assert json.loads(runs["set"][runs["point"] == 2][0]) == {"turntable.rate_deg_s": 20}
    assert (tmp_path / "sw" / "sweep-turntable.rate_deg_s.png").is_file()
    # common random numbers: run i has the same seed at every point
    assert list(runs["seed"][runs["point"] == 0]) == list(runs["seed"][runs["point"] == 2])


def test_a_run_that_raises_is_counted_with_its_reason_and_the_others_go_on(monkeypatch):
    import rins_tools.study.definition as definition

    real = definition.run_seed
    monkeypatch.setattr(definition, "run_seed",     # run 1 gets a seed its worker refuses
                        lambda seed, i: 2**64 if i == 1 else real(seed, i))
    s = run_study(montecarlo(runs=3, duration="120"), workers=2, stream=quiet()).summary
    assert s["runs_failed"] == 1 and s["runs_ok"] == 2
    (f,) = s["failures"]
    assert f["run"] == 1 and "imu.seed" in f["reason"]
    assert s["radial_error_m"]["max"][0] > 0


def test_a_run_that_raises_inside_the_engine_is_a_result(monkeypatch):
    import rins_tools.batch as batch

    def broken(*args, **kwargs):
        raise FloatingPointError("overflow in the strapdown kernel")
    monkeypatch.setattr(batch, "simulate", broken)
    d = montecarlo(runs=1)
    r = run_task(next(d.run_specs(d.points[0])))
    assert not r.ok and r.error == "FloatingPointError: overflow in the strapdown kernel"


def test_commands_parse_their_options_and_refuse_bad_input(tmp_path):
    from rins_tools.commands import montecarlo as mc
    from rins_tools.commands import sweep as sw

    p = argparse.ArgumentParser()
    mc.add_arguments(p)
    args = p.parse_args(["--runs", "5", "--seed", "3", "--workers", "2", "--out", "x", "--resume"])
    assert (args.runs, args.seed, args.workers, args.out, args.resume) == (5, 3, 2, "x", True)
    with pytest.raises(SystemExit):
        p.parse_args(["--runs", "0"])
    with pytest.raises(SystemExit):
        p.parse_args(["--runs", "2", "--workers", "2", "--scheduler", "tcp://h:8786"])
    q = argparse.ArgumentParser()
    sw.add_arguments(q)
    args = q.parse_args(["--vary", "turntable.stop_s=10,30", "--vary", "imu.rate_hz=10,20"])
    assert args.runs == 1 and len(args.vary) == 2
    for extra in ({"resume": True, "out": None},):
        ns = argparse.Namespace(scenario=SCENARIO, overrides=SETS, duration=DURATION, runs=1,
                                seed=None, workers=1, scheduler=None, json=None, **extra)
        with pytest.raises(UserError, match="--resume"):
            mc.cmd_montecarlo(ns)


def test_scheduler_addresses_and_the_workers_allocator():
    import sys

    from rins_tools.study.engine import normalize_address
    from rins_tools.study.task import tune_allocator

    assert normalize_address("tcp://10.0.0.5:8786") == "tcp://10.0.0.5:8786"
    assert normalize_address("node7:8786") == "tcp://node7:8786"
    for bad in ("", "tcp://", "two words:1", "http://x:1/path"):
        with pytest.raises(UserError, match="--scheduler"):
            normalize_address(bad)
    # a Dask nanny's MALLOC_TRIM_THRESHOLD_ costs the batch engine ~45 %; every task undoes it
    assert tune_allocator() or sys.platform != "linux"
