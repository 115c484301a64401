"""Gyrocompass self-alignment (ins.alignment: gyrocompass) against the textbook and the
truth, through the batch engine (rins_ins.alignment is the core both paths share)."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from rins_common import earth
from rins_common.earth import OMEGA_IE
from rins_common.rotation import quat_mul
from rins_common.units import ARCMIN, DEG_H, NS
from rins_ins.alignment import Aligner, predicted_covariance
from rins_ins.config import InsConfig
from rins_tools.batch import BatchEngine, simulate
from rins_tools.scenario import load_scenario

#: A fast stand: 20 Hz, 5 min alignment, one output after it.
FAST = ("imu.rate_hz=20", "ins.alignment=gyrocompass", "ins.alignment_s=300",
        "duration_s=302")


def _align(name: str, sets: tuple[str, ...], chunk: int = 1 << 17) -> BatchEngine:
    eng = BatchEngine(load_scenario(name, list(sets)), chunk)
    for _ in eng.chunks():
        if eng.nav.alignment is not None:
            break
    return eng


def test_east_gyro_bias_gives_the_textbook_heading_error():
    """Noise-free stand, gimbal held (attitude A: x = East), only an east gyro bias: the
    heading error is eps_E / (W cos L) (rins_ins.alignment, F4).

    Tolerance 1e-3 (measured: 2e-7): the filter could give part of the east drift to its
    bias state (at most the share of its prior, (0.003 deg/h = 0.85 arcmin / the 2 deg
    heading prior)^2 = 5e-5), the coarse heading error decays to (sigma_post /
    sigma_prior)^2 ~ 1e-5 of itself, and psi_N (the W sin L psi_N term) is held at zero by
    the velocity measurement. The sign: psi_U = +eps_E / (W cos L) is a rotation about Up,
    the yaw difference NavError reports.
    """
    eps = 0.01
    eng = _align("paper-fig2-fixed", FAST + (f"imu.gyro.bias_deg_h=[{eps}, 0, 0]",))
    al = eng.alignment_summary()
    lat = eng.scenario.site.lat_rad
    expect = eps * DEG_H / (OMEGA_IE * np.cos(lat)) / ARCMIN
    assert al["duration_s"] == pytest.approx(300.0)
    assert al["heading_error_arcmin"] == pytest.approx(expect, rel=1e-3)
    # no accelerometer error: the tilt is exact to the filter's resolution
    assert abs(al["roll_error_arcsec"]) < 0.05 and abs(al["pitch_error_arcsec"]) < 0.05


def test_ideal_sensors_align_to_the_numerical_floor_and_navigate_from_the_end():
    """No sensor error, yuan16 running: the aligned attitude is the truth to 0.05 arcsec
    (the 20 Hz strapdown's own floor through the turns: 9e-3 arcsec of heading here,
    1e-3 at 100 Hz), the first output is the first stamp after the alignment, and the
    summary has the alignment."""
    sc = load_scenario("ideal", list(FAST))
    r = simulate(sc)
    al = r.extra["alignment"]
    assert abs(al["heading_error_arcmin"]) * 60.0 < 0.05
    assert abs(al["roll_error_arcsec"]) < 0.05 and abs(al["pitch_error_arcsec"]) < 0.05
    assert r.t_ns[0] == 301 * NS and len(r.t_ns) == 2
    assert r.errors.radial_error_m[-1] < 1e-3


def test_alignment_is_chunk_invariant():
    a = _align("navgrade", FAST, chunk=1 << 17).nav.alignment
    b = _align("navgrade", FAST, chunk=997).nav.alignment
    assert a.t_ns == b.t_ns
    np.testing.assert_array_equal(a.rot_n_imu, b.rot_n_imu)
    np.testing.assert_array_equal(a.cov, b.cov)


def test_predicted_covariance_is_the_filters():
    """The covariance recursion alone, on the schedule's attitudes, gives the filter's
    1-sigma (what seeds the emulated INS's covariance): the running filter uses the
    strapdown's attitudes (the truth to arcseconds), so they agree to 1 %."""
    eng = _align("navgrade", FAST)
    sc = eng.scenario
    sched = sc.turntable.schedule()
    q_nv = np.asarray(sc.site.rot_n_vehicle, dtype=float)
    P = predicted_covariance(sc.site, sc.ins, lambda t: quat_mul(q_nv, sched.rot_vehicle_imu(t)),
                             sc.imu.rate_hz)
    np.testing.assert_allclose(np.sqrt(np.diag(P)[:3]), eng.nav.alignment.sigma_psi_rad,
                               rtol=0.01)


def test_aligner_refuses_the_pole():
    from rins_common.errors import UserError
    from rins_common.site import Site
    with pytest.raises(UserError, match="ins.alignment"):
        Aligner(Site(latitude_deg=89.0), InsConfig(alignment="gyrocompass"))


@pytest.mark.parametrize("item", ["ins.alignment=compass", "ins.alignment_s=-1",
                                  "ins.alignment_s=5", "ins.alignment_velocity_sigma_m_s=0"])
def test_bad_alignment_keys_exit_2(item):
    proc = subprocess.run(
        [sys.executable, "-m", "rins_tools.cli", "batch", "--duration", "10s",
         "--set", item], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert item.split("=")[0] in proc.stderr and "Traceback" not in proc.stderr


HELD = ["imu.rate_hz=10", "turntable.sequence=none", "ins.alignment=gyrocompass"]


def _seed(sc):
    from rins_analytic.covariance import CovarianceTracker
    from rins_tools.alignment_seed import alignment_seed
    tr = CovarianceTracker.from_scenario(sc)
    return tr, alignment_seed(sc.site, sc.turntable, sc.ins, sc.imu, None,
                              tuple(tr.constants), tuple(tr.coloured))


def test_the_seed_holds_the_gyrocompass_relations():
    """Gimbal held, block level and heading east: the alignment leaves the tilt that
    cancels each horizontal accelerometer bias, ``phi_N = b_E / g``, ``phi_E = -b_N / g``,
    and the heading that cancels the east gyro bias, ``phi_U = -eps_E / (W cos L)``
    (Titterton & Weston 10.3): the seed's sensitivities hold them to 1 % (the filter's
    convergence in 540 s: measured 0.2 % and 0.01 %)."""
    from rins_common.units import UG
    sc = load_scenario("ideal", HELD + ["imu.accel.bias_sigma_ug=10",
                                        "imu.gyro.bias_sigma_deg_h=0.001"])
    tr, (P0, S0, X0) = _seed(sc)
    col = {label: j for j, label in enumerate(tr.constants)}
    g = float(earth.normal_gravity(sc.site.lat_rad))
    w_cos = earth.OMEGA_IE * np.cos(sc.site.lat_rad)
    assert S0[1, col["imu.accel.bias_ug[x]"]] == pytest.approx(UG / g, rel=1e-2)
    assert S0[0, col["imu.accel.bias_ug[y]"]] == pytest.approx(-UG / g, rel=1e-2)
    assert S0[2, col["imu.gyro.bias_deg_h[x]"]] == pytest.approx(-DEG_H / w_cos, rel=1e-2)
    eig = np.linalg.eigvalsh(P0)             # the rest: a covariance, to rounding
    assert eig.min() > -1e-8 * eig.max() and not X0.size


def test_the_seed_cancels_the_bias_it_absorbed():
    """An accelerometer bias alone, gimbal held: the truth-aligned INS makes a Schuler
    error of ``R b / g`` (the tracker without seed, 103 m at 30 min), the self-aligned one
    almost none, its tilt having absorbed the bias (the seeded tracker: measured 8.6 m,
    the filter's own covariance had made it larger, 117 m); asserted below 15 %."""
    from rins_analytic.covariance import CovarianceTracker
    from rins_tools.alignment_seed import scenario_tracker
    sc = load_scenario("ideal", HELD + ["imu.accel.bias_sigma_ug=10"])
    t = np.array([1800]) * NS
    plain = CovarianceTracker.from_scenario(sc).position_covariances_enu(t)[0]
    seeded = scenario_tracker(sc).position_covariances_enu(t)[0]
    assert np.sqrt(plain[1, 1]) > 50.0
    assert np.sqrt(seeded[1, 1]) < 0.15 * np.sqrt(plain[1, 1])


def test_the_seeded_tracker_starts_at_the_alignments_end():
    """The seed applies from the end of the alignment: before it the covariance is the
    seed's (no position error: the INS is aligning at its known position); after it the
    system is time-invariant here (gimbal held, white noise only), so the seeded tracker
    at ``t_end + tau`` equals one seeded at 0 at ``tau`` (to rounding)."""
    from rins_analytic.covariance import CovarianceTracker
    from rins_tools.alignment_seed import navigation_start_ns
    sc = load_scenario("ideal", HELD + ["imu.gyro.arw_deg_rth=0.0007", "ins.alignment_s=300"])
    t_end = navigation_start_ns(sc.ins, sc.imu.rate_hz)
    assert t_end == 300 * NS
    _, (P0, S0, X0) = _seed(sc)
    late, early = CovarianceTracker.from_scenario(sc), CovarianceTracker.from_scenario(sc)
    late.seed(P0, t_end, S0, X0)
    early.seed(P0, 0, S0, X0)
    assert np.abs(late.position_covariance_enu(100 * NS)).max() == 0.0
    tau = np.array([60, 600, 1800]) * NS
    a = late.position_covariances_enu(t_end + tau)
    b = early.position_covariances_enu(tau)
    assert a.max() > 1.0
    np.testing.assert_allclose(a, b, rtol=1e-9)
