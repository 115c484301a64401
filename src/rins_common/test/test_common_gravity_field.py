"""The gravity disturbance: conventions, the random field's consistency and statistics."""
from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from rins_common import earth
from rins_common.errors import UserError
from rins_common.gravity_field import MGAL, GravityConfig, GravityField
from rins_common.units import ARCSEC, DEG


def test_constant_disturbance_follows_the_documented_convention():
    f = GravityField(GravityConfig(deflection_xi_arcsec=5.0, deflection_eta_arcsec=-3.0,
                                   anomaly_mgal=40.0))
    lat = np.array([36.0, -10.0]) * DEG
    dg = f.disturbance_n(lat, 127.0 * DEG, 0.0)
    gamma = earth.normal_gravity(lat, 0.0)
    assert_allclose(dg[:, 0], -gamma * -3.0 * ARCSEC, rtol=1e-15)
    assert_allclose(dg[:, 1], -gamma * 5.0 * ARCSEC, rtol=1e-15)
    assert_allclose(dg[:, 2], -40.0 * MGAL, rtol=1e-15)
    # zenith 5 arcsec north of the normal: the plumb line's "up" leans north, gravity
    # (pointing down) gets a southward component
    assert dg[0, 1] < 0
    assert GravityField(GravityConfig()).normal


@pytest.fixture(scope="module")
def field():
    return GravityField(GravityConfig(random_anomaly_mgal=30.0, random_seed=7,
                                      random_waves=1024))


def test_deflections_are_the_gradient_of_the_potential(field):
    # central differences 50 m apart; the shortest wavelength is 10 km, so the truncation
    # error is (2 pi 50 / 1e4)^2 / 6 = 1.6e-4 of the value; 1e-3 of the RMS is allowed
    rng = np.random.default_rng(1)
    lat = rng.uniform(-80, 80, 200) * DEG
    lon = rng.uniform(-180, 180, 200) * DEG
    rm, rn = earth.principal_radii(lat, 0.0)
    d = 50.0
    gamma = earth.normal_gravity(lat, 0.0)
    dT_dN = (field.potential(lat + d / rm, lon) - field.potential(lat - d / rm, lon)) / (2 * d)
    dlon = d / (rn * np.cos(lat))
    dT_dE = (field.potential(lat, lon + dlon) - field.potential(lat, lon - dlon)) / (2 * d)
    xi, eta, _ = field.deflection_anomaly(lat, lon)
    rms = 30.0 * MGAL / (9.8 * np.sqrt(3))
    assert_allclose(xi, -dT_dN / gamma, rtol=0, atol=1e-3 * rms)
    assert_allclose(eta, -dT_dE / gamma, rtol=0, atol=1e-3 * rms)


def test_random_field_has_the_documented_rms(field):
    # 4000 points over the globe, thousands of wavelengths apart: the spatial mean of each
    # cos^2 is 1/2 and the cross terms vanish, so the anomaly RMS is sigma; sampling error
    # of an RMS from 4000 near-independent values ~ 1/sqrt(2 * 4000) = 1.1 %: allow 5 %.
    rng = np.random.default_rng(2)
    n = 4000
    lat = np.arcsin(rng.uniform(-1, 1, n))
    lon = rng.uniform(-np.pi, np.pi, n)
    xi, eta, dg = field.deflection_anomaly(lat, lon)
    assert_allclose(np.sqrt(np.mean(dg**2)) / MGAL, 30.0, rtol=0.05)
    # isotropic directions: each horizontal component carries 1/3 of |k|^2
    gamma = earth.normal_gravity(lat, 0.0)
    sigma_defl = 30.0 * MGAL / (np.mean(gamma) * np.sqrt(3))
    assert_allclose(np.sqrt(np.mean(xi**2)), sigma_defl, rtol=0.08)
    assert_allclose(np.sqrt(np.mean(eta**2)), sigma_defl, rtol=0.08)
    assert 2.5 < sigma_defl / ARCSEC < 4.5     # ~3.6 arcsec: what the docs say


def test_random_field_is_a_fixed_function_of_the_seed():
    cfg = GravityConfig(random_anomaly_mgal=20.0, random_seed=3)
    a = GravityField(cfg).disturbance_n(0.3, 1.2, 10.0)
    assert_allclose(GravityField(cfg).disturbance_n(0.3, 1.2, 10.0), a, rtol=0, atol=0)
    b = GravityField(GravityConfig(random_anomaly_mgal=20.0, random_seed=4)).disturbance_n(
        0.3, 1.2, 10.0)
    assert not np.allclose(a, b)


def test_bad_wavelength_band():
    with pytest.raises(UserError, match=r"site\.gravity\.random_wavelength_min_km: 600"):
        GravityConfig.from_values({"random_wavelength_min_km": 600.0,
                                   "random_wavelength_max_km": 500.0})
