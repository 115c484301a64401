"""``./rins analyze``: files, table and exit status (ROS-free, short durations)."""
from __future__ import annotations

import numpy as np

from rins_tools import cli


def test_analyze_writes_the_figures_and_the_table(tmp_path, capsys):
    out = tmp_path / "an"
    code = cli.main(["analyze", "--scenario", "paper-fig3", "--duration", "1h",
                     "--out", str(out)])
    assert code == 0
    printed = capsys.readouterr().out
    for name in ("latitude.png", "position.png", "analysis.txt", "cycles.csv"):
        f = out / name
        assert f.is_file() and f.stat().st_size > 0, name
    assert (out / "latitude.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    table = (out / "analysis.txt").read_text()
    assert table in printed
    assert "peak |lat error| linear model" in table
    assert "closed form" in table
    data = np.genfromtxt(out / "cycles.csv", delimiter=",", names=True)
    assert list(data["t_s"]) == [0.0, 720.0, 1440.0, 2160.0, 2880.0, 3600.0]
    # The closed form's classical responses are off by up to ~25 m whatever the span
    # (O(W / w_s) of the Schuler amplitude, see rins_analytic.test_analytic_closed_form); in the
    # first hour the signal is only 90 m, so the bound here is 20 % of that peak.
    peak = np.nanmax(np.abs(data["linear_m"]))
    assert 50.0 < peak < 200.0
    assert np.nanmax(np.abs(data["closed_form_m"] - data["linear_m"])) < 0.2 * peak


def test_analyze_bad_key_is_exit_2(tmp_path, capsys):
    code = cli.main(["analyze", "--scenario", "paper-fig2", "--set", "imu.gyro.nope=1",
                     "--out", str(tmp_path / "x")])
    assert code == 2
    err = capsys.readouterr().err
    assert "imu.gyro.nope" in err and "Traceback" not in err
