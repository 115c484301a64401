"""rins_tools.summary: the contract's summary JSON from NavError records (ROS-free)."""
from __future__ import annotations

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest
from numpy.testing import assert_allclose

from rins_common.errors import UserError
from rins_common.units import NMI
from rins_tools.summary import (
    CONTRACT_KEYS,
    ErrorSeries,
    check_json_target,
    format_summary,
    summarize,
    write_json,
)


def _record(t_s: float, lat: float, lon: float, status: int = 0, imu: int = 0,
            missing: int = 0):
    sec = int(t_s)
    return SimpleNamespace(header=SimpleNamespace(stamp=SimpleNamespace(
        sec=sec, nanosec=int(round((t_s - sec) * 1e9)))), lat_error_m=lat, lon_error_m=lon,
        radial_error_m=math.hypot(lat, lon), status=status, imu_samples=imu,
        gimbal_missing=missing)


def test_every_contract_key_and_the_values():
    recs = [_record(1.0, 1.0, -2.0, imu=100), _record(2.0, -3.0, 4.0, imu=200),
            _record(3.0, 0.5, -1.0, imu=300, missing=2)]
    s = summarize(ErrorSeries.from_records(recs), scenario="x", mode="run", duration_s=3.0,
                  imu_rate_hz=100.0, wall_s=0.5, lost_samples=0)
    assert list(s)[:len(CONTRACT_KEYS)] == list(CONTRACT_KEYS)
    assert s["samples"] == {"imu": 300, "gimbal": 298, "fix": 3}
    assert s["lat_error_m"] == {"final": 0.5, "peak_abs": 3.0}
    assert s["lon_error_m"] == {"final": -1.0, "peak_abs": 4.0}
    # radial: hypot of the records; nmi = m / 1852 exactly
    assert_allclose(s["radial_error_m"]["peak"], 5.0, rtol=0, atol=1e-15)
    assert_allclose(s["radial_error_m"]["final"], math.hypot(0.5, 1.0), rtol=0, atol=1e-15)
    assert_allclose(s["radial_error_nmi"]["peak"], 5.0 / NMI, rtol=1e-15)
    assert s["speed_x"] == 6.0 and s["wall_s"] == 0.5
    json.dumps(s, allow_nan=False)  # strict JSON


def test_records_without_truth_or_nonfinite_do_not_count():
    recs = [_record(1.0, 1.0, 1.0), _record(2.0, 100.0, 100.0, status=64),
            _record(3.0, math.nan, 0.0), _record(4.0, 2.0, 0.0)]
    s = summarize(ErrorSeries.from_records(recs), scenario="x", mode="report", duration_s=4.0,
                  imu_rate_hz=None, wall_s=None, lost_samples=0)
    assert s["lat_error_m"] == {"final": 2.0, "peak_abs": 2.0}
    assert s["samples"]["fix"] == 4  # every output counts as published
    assert s["wall_s"] is None and s["speed_x"] is None and s["imu_rate_hz"] is None
    json.dumps(s, allow_nan=False)


def test_empty_run_gives_nulls_not_nans():
    s = summarize(ErrorSeries.empty(), scenario="x", mode="run", duration_s=0.0,
                  imu_rate_hz=20.0, wall_s=1.0, lost_samples=5,
                  extra={"complete": False})
    assert s["lat_error_m"] == {"final": None, "peak_abs": None}
    assert s["radial_error_nmi"] == {"final": None, "peak": None}
    assert s["lost_samples"] == 5 and s["complete"] is False
    assert "INCOMPLETE" in format_summary(s)


def test_explicit_counts_win_over_the_records():
    s = summarize(ErrorSeries.from_rows([(10, 1.0, 1.0, 1.4, 0, 7, 0)]), scenario="x",
                  mode="batch", duration_s=1.0, imu_rate_hz=10.0, wall_s=1.0, lost_samples=0,
                  samples={"imu": 10, "gimbal": 10})
    assert s["samples"] == {"imu": 10, "gimbal": 10, "fix": 1}


def test_unknown_mode_is_refused():
    with pytest.raises(ValueError, match="mode"):
        summarize(ErrorSeries.empty(), scenario="x", mode="fast", duration_s=1.0,
                  imu_rate_hz=1.0, wall_s=1.0, lost_samples=0)


def test_json_targets(tmp_path):
    s = summarize(ErrorSeries.from_rows([(NS, 1.0, 2.0, 3.0, 0, 1, 0) for NS in (1,)]),
                  scenario="x", mode="run", duration_s=1.0, imu_rate_hz=1.0, wall_s=1.0,
                  lost_samples=0)
    write_json(s, tmp_path / "s.json")
    assert json.loads((tmp_path / "s.json").read_text()) == s
    check_json_target(str(tmp_path / "new.json"))
    with pytest.raises(UserError, match="does not exist"):
        check_json_target(str(tmp_path / "nope" / "s.json"))
    with pytest.raises(UserError, match="is a directory"):
        check_json_target(str(tmp_path))
    with pytest.raises(UserError, match="cannot write"):
        write_json(s, tmp_path / "nope" / "s.json")


def test_columns_keep_dtype_and_order():
    e = ErrorSeries.from_rows([(5, 1.0, 2.0, 3.0, 64, 9, 1), (6, 4.0, 5.0, 6.0, 0, 10, 1)])
    assert e.t_ns.dtype == np.int64 and list(e.t_ns) == [5, 6]
    assert list(e.valid()) == [False, True]
