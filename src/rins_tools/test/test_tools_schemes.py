"""``./rins schemes`` (rins_tools.commands.schemes): files, contract JSON, bad input."""
from __future__ import annotations

import argparse
import json

import numpy as np
import pytest

from rins_common.errors import UserError
from rins_tools.commands import schemes


def run(*argv):
    p = argparse.ArgumentParser()
    schemes.add_arguments(p)
    return schemes.cmd_schemes(p.parse_args(list(argv)))


def test_outputs_and_contract_json(tmp_path, capsys):
    out, js = tmp_path / "o", tmp_path / "s.json"
    assert run("--sequences", "single4", "--duration", "2h", "--sim-duration", "1h",
               "--terms", "gyro.bias.x,gyro.bias.z,gyro.misalignment.xz",
               "--out", str(out), "--json", str(js)) == 0
    for f in ("schemes.md", "schemes.csv", "schemes.png", "check.csv"):
        assert (out / f).stat().st_size > 0
    d = json.loads(js.read_text())
    assert d["mode"] == "schemes" and d["duration_s"] == 7200.0
    assert set(d["peak_radial_error_m"]) == {"single4", "yuan16", "none"}
    assert d["unit"]["gyro.misalignment.xz"] == "1 arcsec"
    assert set(d["peak_lat_error_m"]["yuan16"]) == {"gyro.bias.x", "gyro.bias.z",
                                                    "gyro.misalignment.xz"}
    # the simulation confirms the sample cells it ran (1 h, one unit): within 0.1 %
    assert {(c["sequence"], c["term"]) for c in d["check"]} == {
        ("yuan16", "gyro.bias.x"), ("yuan16", "gyro.misalignment.xz"), ("none", "gyro.bias.x"),
        ("none", "gyro.misalignment.xz"), ("single4", "gyro.bias.z")}
    assert max(c["radial_diff_pct"] for c in d["check"]) < 0.1
    assert "gyro.misalignment.xz" in capsys.readouterr().out


@pytest.mark.parametrize("argv, expect", [
    (("--sequences", "yuan17"), "--sequences: 'yuan17' is not a known sequence; allowed: yuan16"),
    (("--terms", "gyro.bias.q"), "--terms: term 'gyro.bias.q' is not known; allowed: "
                                 "gyro.bias.x"),
    (("--set", "imu.gyro.bias_deg_h=[1,0,0]"), "--set: 'imu.gyro.bias_deg_h' is not allowed"),
    (("--duration", "5parsecs"), "--duration"),
])
def test_bad_input_names_value_and_allowed(tmp_path, argv, expect):
    with pytest.raises(UserError, match=expect.replace("[", r"\[").replace(".", r"\.")):
        run(*argv, "--sim-duration", "0", "--out", str(tmp_path / "x"))


def test_rows_of_the_units_own_errors(tmp_path):
    """The unit's own error sources are rows too (issue 14). A deflection xi is a
    specific-force error fixed in ENU: no sequence touches it, and the latitude error
    swings as ``R xi (1 - cos ws t)`` (Schuler, 84 min), peaking near ``2 R xi`` = 61.7 m
    per arcsec within 2 h (the Foucault turn between latitude and longitude, W sin L times
    one period, 0.34 rad, and the ellipsoid's radii take the rest: 1.5 %). Encoder and
    gimbal-geometry rows are attitude only: the block navigates from its own increments,
    so the position error is exactly zero."""
    from rins_common import earth
    from rins_common.units import ARCSEC

    js = tmp_path / "s.json"
    assert run("--sequences", "yuan16", "--duration", "2h", "--sim-duration", "0",
               "--terms", "gravity.deflection.xi,encoder.inner.harmonic1,imu.mounting.z,"
               "gimbal.base_misalignment.x,gyro.bias.x", "--out", str(tmp_path / "o"),
               "--json", str(js)) == 0
    d = json.loads(js.read_text())
    assert d["unit"]["gravity.deflection.xi"] == "1 arcsec"
    xi = {s: d["peak_lat_error_m"][s]["gravity.deflection.xi"] for s in ("yuan16", "none")}
    assert xi["yuan16"] == pytest.approx(xi["none"], rel=1e-9)
    r = float(earth.principal_radii(36.0 * np.pi / 180.0, 0.0)[0])
    assert xi["yuan16"] == pytest.approx(2.0 * r * ARCSEC, rel=0.015)
    for s in ("yuan16", "none"):
        for name in ("encoder.inner.harmonic1", "imu.mounting.z", "gimbal.base_misalignment.x"):
            assert d["peak_radial_error_m"][s][name] < 1e-9, (s, name)
    md = (tmp_path / "o" / "schemes.md").read_text()
    assert "imu.mounting.z (attitude only)" in md
