"""``./rins optimize``: bad input, the best schedule YAML accepted by turntable.sequence,
the linear-model cost confirmed by the batch simulation of the final candidate, and the
search on the Dask engine giving the in-process result."""
from __future__ import annotations

import argparse
import json
import re

import pytest

from rins_common.errors import UserError
from rins_tools import cli
from rins_tools.commands import optimize
from rins_tools.scenario import load_scenario


def _args(*argv: str) -> argparse.Namespace:
    """The namespace ``./rins optimize ARGV`` gives (the CLI's scenario options + ours)."""
    p = argparse.ArgumentParser()
    cli._add_scenario_options(p)
    optimize.add_arguments(p)
    return p.parse_args(list(argv))


@pytest.mark.parametrize("argv, match", [
    (("--steps", "7"), r"--steps: '7' cannot close a cycle; allowed: a range holding an even"),
    (("--steps", "a-b"), r"--steps: 'a-b' is not allowed; expected N or LO-HI"),
    (("--time-limit", "soon"), r"--time-limit: 'soon' is not a duration")])
def test_bad_input(argv, match):
    with pytest.raises(UserError, match=match):
        optimize.cmd_optimize(_args(*argv))


def test_workers_and_scheduler_exclude_each_other(capsys):
    """Refused by the parser (exit 2) before anything runs; the bad values of each are in
    test_tools_design_input.py."""
    with pytest.raises(SystemExit) as exc:
        cli.main(["optimize", "--workers", "2", "--scheduler", "tcp://h:8786"])
    assert exc.value.code == 2
    assert re.search(r"argument --scheduler: not allowed with argument --workers",
                     capsys.readouterr().err)


def test_moving_vehicle_is_refused(tmp_path):
    with pytest.raises(UserError, match=r"--scenario: vehicle.motion .* is not allowed with "
                                         r"optimize; allowed: a moored scenario"):
        optimize.cmd_optimize(_args("--scenario", "ship-transit", "--duration", "1h",
                                    "--time-limit", "1s", "--out", str(tmp_path / "o")))


def test_optimize_navgrade_short(tmp_path):
    """navgrade, 2 h, a 10 s search of 16-step cycles: the best is no worse than yuan16 by
    the linear model (yuan16 starts the search); its YAML runs as turntable.sequence; and
    the batch simulation of the error set over 1 h agrees with the linear model's peak over
    the same hour within 0.1 % (docs/design-tools.md: <= 0.009 % for the sample cells; the
    dropped second-order products and the temperature-free set leave the same order)."""
    out, js = tmp_path / "out", tmp_path / "o.json"
    rc = optimize.cmd_optimize(_args("--scenario", "navgrade", "--set", "ins.alignment=truth",
                                     "--duration", "2h",
                                     "--steps", "16", "--time-limit", "10s",
                                     "--sim-duration", "1h", "--out", str(out),
                                     "--json", str(js)))
    assert rc == 0
    s = json.loads(js.read_text())
    lin = s["linear_peak_radial_m"]
    assert lin["optimized"] <= lin["yuan16"]
    assert s["evaluations"] > 0 and s["best"]["steps"] == 16
    sc = load_scenario("navgrade", [f"turntable.sequence={out / 'best.yaml'}"], "10min")
    assert len(sc.turntable.schedule().steps) == 16
    for name in ("optimized", "yuan16", "yuan16-improved"):
        assert s["sim"][name] == pytest.approx(s["sim"][f"linear_{name}"], rel=1e-3)


def test_dask_search_equals_the_serial_one(tmp_path):
    """The same seed and candidate budget on an embedded cluster of 2 workers gives the
    in-process best, bit for bit: each task's candidates depend on the seed, its place in
    the round-robin and its cell's best before it only (rins_analytic.optimize.Visit), and
    a cell's tasks run in order wherever they run. 30 min, 8 steps (10 cells), 12 tasks of
    256 candidates, so both workers take tasks and some cells get a second task."""
    common = ("--scenario", "navgrade", "--set", "ins.alignment=truth", "--duration", "30min",
              "--steps", "8",
              "--candidates", "3000", "--seed", "5")
    out = {}
    for name, extra in (("serial", ()), ("dask", ("--workers", "2"))):
        js = tmp_path / f"{name}.json"
        assert optimize.cmd_optimize(_args(*common, *extra, "--out", str(tmp_path / name),
                                           "--json", str(js))) == 0
        out[name] = json.loads(js.read_text())
    a, b = out["serial"], out["dask"]
    assert a["engine"] == {"scheduler": "in-process", "workers": 1}
    assert b["engine"] == {"scheduler": "local", "workers": 2}
    assert a["best"] == b["best"]
    assert a["search"] == b["search"]
    assert a["search"]["tasks"] == 12 and a["search"]["stopped_by"] == "candidates"
    assert a["evaluations"] == b["evaluations"] == 12 * 256
    assert (tmp_path / "serial" / "best.yaml").read_text() == \
        (tmp_path / "dask" / "best.yaml").read_text()
