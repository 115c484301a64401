"""IMU sample times: re-exported from :mod:`rins_common.timing` (their one home).

Kept so that ``from rins_imu_sim.timing import sample_times_ns`` keeps working; new code
imports ``rins_common.timing``.
"""
from __future__ import annotations

from rins_common.timing import sample_index, sample_times_ns

__all__ = ["sample_times_ns", "sample_index"]
