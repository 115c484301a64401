"""Every built-in rotation sequence runs through the batch engine (the simulator's truth
integrates simultaneous two-axis turns too): error-free, the position error stays at the
numerical floor (a few mm in 10 min), never NaN."""
from __future__ import annotations

import numpy as np
import pytest

from rins_kinematics.schedule import BUILTIN
from rins_tools.batch import simulate
from rins_tools.scenario import load_scenario


@pytest.mark.parametrize("sequence", sorted(BUILTIN))
def test_builtin_sequence_error_free_floor(sequence):
    sc = load_scenario("ideal", [f"turntable.sequence={sequence}", "imu.rate_hz=50"], "600s")
    r = simulate(sc)
    radial = r.errors.radial_error_m
    assert np.all(np.isfinite(radial))
    assert radial.max() < 0.05, f"{sequence}: {radial.max():.4f} m"
