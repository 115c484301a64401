"""The one list of noise terms (rins_imu_sim.config.NOISE_TERMS) is what the simulator's
noise streams, the deterministic part of the errors and the covariance tracker follow."""
from __future__ import annotations

from dataclasses import fields, replace

import pytest

import rins_analytic as an
from rins_common.site import Site
from rins_imu_sim.config import (
    GAUSS_MARKOV,
    NOISE_TERMS,
    QUANTIZATION,
    WHITE,
    AccelConfig,
    GyroConfig,
    ImuConfig,
)
from rins_imu_sim.model import STREAMS
from rins_kinematics.schedule import none, yuan16

CONFIGS = {"gyro": GyroConfig, "accel": AccelConfig}


def test_every_term_is_a_key_of_its_sensor_with_its_own_stream():
    for term in NOISE_TERMS:
        keys = {f.name for f in fields(CONFIGS[term.sensor])}
        assert term.key in keys, term
        assert (term.tau_key in keys) if term.process == GAUSS_MARKOV else term.tau_key is None
        assert term.unit > 0
    assert len({t.name for t in NOISE_TERMS}) == len(NOISE_TERMS)
    drawn = {t.name: t.stream for t in NOISE_TERMS if t.stream is not None}
    assert STREAMS == {"constants": 0, **drawn}
    assert sorted(STREAMS.values()) == list(range(len(STREAMS)))   # no index lost or shared


def _only(term, value: float = 1.0) -> ImuConfig:
    part = replace(CONFIGS[term.sensor](), **{term.key: value})
    return ImuConfig(rate_hz=10.0, **{term.sensor: part})


@pytest.mark.parametrize("term", NOISE_TERMS, ids=lambda t: t.name)
def test_each_term_is_off_in_the_deterministic_config_and_seen_by_the_tracker(term):
    imu = _only(term)
    assert term.value(imu) == 1.0 and term.si(imu) == term.unit
    assert term.value(an.deterministic_config(imu)) == 0.0
    held = an.CovarianceTracker(none(), Site(), imu)
    turning = an.CovarianceTracker(yuan16(), Site(), imu)
    if term.process == QUANTIZATION:
        assert not turning.enabled
        assert turning.approximations == ["output quantization not modelled (bounded error)"]
        return
    assert held.enabled and held.exact                   # the gimbal held: exact
    cov = held.position_covariance_enu(600 * 10**9)
    assert cov[0, 0] > 0 and cov[1, 1] > 0
    assert turning.enabled and turning.exact             # turning too: block-frame states
    coloured = [t.label for t in turning._terms]
    assert coloured == ([] if term.process == WHITE else [term.label])
