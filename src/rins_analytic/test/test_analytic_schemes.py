"""Unit-term responses of the linear model (rins_analytic.schemes): the paper's two
findings as cells, the periodic algebra against the plain recursion, the catalogue."""
from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from rins_analytic import schemes as sc
from rins_common.errors import UserError
from rins_common.site import Site
from rins_common.units import DAY, HOUR
from rins_kinematics.schedule import builtin

SITE = Site(latitude_deg=36.0, longitude_deg=127.0, height_m=0.0)
PAPER = [sc.term("gyro.bias.x"), sc.term("gyro.misalignment.xz")]


def test_catalogue_names_and_units():
    names = [t.name for t in sc.TERMS]
    assert len(names) == len(set(names)) == 48
    for must in ("gyro.bias.x", "gyro.misalignment.xz", "accel.bias.y", "gyro.flexure.xz",
                 "gyro.g_sensitivity.z", "gyro.asymmetry.z", "accel.scale_factor.z"):
        assert must in names
    assert sc.term("gyro.bias.x").unit_label == "0.01 deg/h"
    assert sc.term("gyro.misalignment.xz").scenario_key == "imu.gyro.misalignment_arcsec.xz"
    with pytest.raises(UserError, match=r"term 'gyro.bias.w' is not known; allowed: gyro.bias.x"):
        sc.term("gyro.bias.w")


def test_paper_findings_as_cells():
    """24 h at 36 N: yuan16's Fig. 2 cell is 9.283 m (docs/analytic.md, M&S 9.283 m), and
    5 arcsec of Gsf_xz costs 60.7 times 0.01 deg/h of x bias (paper: ~52 predicted, ~60
    observed; M&S 60.7); without rotation the bias cell is eq. (16)'s 4.46 km."""
    y = sc.unit_responses(builtin("yuan16"), SITE, PAPER, DAY)
    n = sc.unit_responses(builtin("none"), SITE, PAPER, DAY)
    assert y.peak_lat_m[0, 0] == pytest.approx(9.283, rel=1e-3)
    assert 5 * y.peak_lat_m[0, 1] / y.peak_lat_m[0, 0] == pytest.approx(60.7, abs=0.1)
    assert n.peak_lat_m[0, 0] == pytest.approx(4462.0, rel=1e-3)
    assert n.peak_lat_m[0, 0] / y.peak_lat_m[0, 0] > 400      # the bias is modulated away


@pytest.mark.parametrize("name", ["yuan16", "none", "dual-continuous", "single4"])
def test_periodic_algebra_equals_the_plain_recursion(name, monkeypatch):
    """The periodic block algebra against ModalPropagator.run step by step (the same
    model, the same inputs): equal to 1e-9 of the peak, over 6 h with uneven horizons."""
    terms = sc.select_terms(["gyro.bias.x", "gyro.scale_factor.z", "accel.bias.y",
                             "gyro.misalignment.xz"])
    kw = dict(horizons_s=[6 * HOUR, 5000.5], history_every_s=600.0)
    fast = sc.unit_responses(builtin(name), SITE, terms, 6 * HOUR, **kw)
    monkeypatch.setattr(sc, "_period_steps", lambda *a: None)
    slow = sc.unit_responses(builtin(name), SITE, terms, 6 * HOUR, chunk_steps=5000, **kw)
    scale = np.max(slow.peak_radial_m)
    assert_allclose(fast.peak_radial_m, slow.peak_radial_m, atol=1e-9 * scale)
    assert_allclose(fast.peak_lat_m, slow.peak_lat_m, atol=1e-9 * scale)
    assert_allclose(fast.final_north_m, slow.final_north_m, atol=1e-9 * scale)
    assert_allclose(fast.north_m, slow.north_m, atol=1e-9 * scale)
    assert_allclose(fast.t_s, slow.t_s)


def test_single_axis_leaves_the_z_bias():
    """About U only, a bias along U is not modulated: single4's z-bias cell equals the
    unrotated one (to the transient of the turns, < 1 %), x is modulated away."""
    t = sc.select_terms(["gyro.bias.x", "gyro.bias.z"])
    s4 = sc.unit_responses(builtin("single4"), SITE, t, DAY)
    n = sc.unit_responses(builtin("none"), SITE, t, DAY)
    assert s4.peak_radial_m[0, 1] == pytest.approx(n.peak_radial_m[0, 1], rel=1e-2)
    assert s4.peak_radial_m[0, 0] < 0.01 * n.peak_radial_m[0, 0]
