"""The linear error model on a moving vehicle and with a lever arm (issue 13).

Independent checks: the moving-base error equations against a numerical Jacobian of the
nonlinear navigation equations; the per-step discretisation against ``scipy.linalg.expm``
and Van Loan; the moving path on a calm moored ship (no sea, heading east: the static
test stand in other clothes) against today's static model; and the model against the
simulation (the batch engine) on ``ship-moored`` and ``ship-transit`` with every
deterministic error of ``navgrade``, on ``ideal`` with a large lever arm, and through the
pole (the Earth-frame form, against the simulation and against the ENU form on a ship).
"""
from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from numpy.testing import assert_allclose

import rins_analytic as an
from rins_analytic import moving as mv
from rins_analytic.dynamics import error_dynamics, moving_error_dynamics, van_loan_noise
from rins_analytic.runner import moving_vehicle
from rins_common import earth
from rins_common.rotation import quat_to_dcm, skew
from rins_common.units import NS
from rins_imu_sim.config import NOISE_TERMS
from rins_ins.config import SECTION as INS_SECTION
from rins_tools.scenario import load_scenario

batch = pytest.importorskip("rins_tools.batch")

#: Every noise term off: what remains of navgrade is deterministic; the INS starts from the
#: true state (the linear model knows no self-alignment's residual).
NOISE_OFF = [f"imu.{t.sensor}.{t.key}=0" for t in NOISE_TERMS]
if INS_SECTION.child("alignment") is not None:
    NOISE_OFF.append("ins.alignment=truth")
#: A moored ship in a flat calm, heading east: the static vehicle on the moving path.
CALM = ["vehicle.motion=moored", "vehicle.sea_state=none", "vehicle.heading_deg=90",
        "imu.lever_arm_m=[0,0,0]"]


# ------------------------------------------------------------------ error equations
def _nav_rates(lat, h, v, C, f_b):
    """Nonlinear navigation equations (no sensor error): ``(C', v', lat', lon', h')``
    with ``omega_ib = 0`` in the attitude (it cancels between INS and truth)."""
    w_in = earth.earth_rate_n(lat) + earth.transport_rate_n(lat, h, v)
    rm, rn = (float(r) for r in earth.principal_radii(lat, h))
    dC = -skew(w_in) @ C
    dv = C @ f_b - np.cross(2.0 * earth.earth_rate_n(lat) + earth.transport_rate_n(lat, h, v), v) \
        + np.array([0.0, 0.0, -float(earth.normal_gravity(lat, h))])
    return dC, dv, v[1] / rm, v[0] / (rn * np.cos(lat)), v[2]


def _numerical_jacobian(lat, h, v, f_n):
    """``d(x')/dx`` of the error state by central differences of :func:`_nav_rates`."""
    C = np.eye(3)
    f_b = f_n.copy()
    ref = _nav_rates(lat, h, v, C, f_b)
    J = np.zeros((9, 9))
    steps = [1e-7] * 3 + [1e-4] * 3 + [1e-8, 1e-8, 1.0]
    for j in range(9):
        cols = []
        for sgn in (1.0, -1.0):
            x = np.zeros(9)
            x[j] = sgn * steps[j]
            Ch = (np.eye(3) - skew(x[0:3])) @ C
            r = _nav_rates(lat + x[6], h + x[8], v + x[3:6], Ch, f_b)
            # phi from C_hat C' = I - [phi x]: d/dt (C_hat C') = -[phi' x]
            dP = -(r[0] @ C.T + Ch @ ref[0].T)
            phi_dot = np.array([dP[2, 1], dP[0, 2], dP[1, 0]])
            cols.append(np.concatenate([phi_dot, r[1] - ref[1], [r[2] - ref[2], r[3] - ref[3],
                                                                r[4] - ref[4]]]))
        J[:, j] = (cols[0] - cols[1]) / (2 * steps[j])
    return J


def test_moving_error_equations_are_the_jacobian_of_the_navigation_equations():
    """Every term of ``moving_error_dynamics`` (free vertical, 15 kn north-east, a heave
    acceleration and a horizontal specific force) against the numerical Jacobian. What
    the model neglects, the radii's latitude derivatives (``v / R^2 dR/dL``, 6e-9 1/s
    here), bounds the dlat column; elsewhere central differences agree to 1e-7 of the
    column's largest entry."""
    lat, h = 0.63, 12.0
    v = np.array([5.5, 5.4, 0.3])
    f_n = np.array([0.02, -0.03, 9.8 + 0.4])
    F = moving_error_dynamics([lat], [h], v[None], f_n[None], "free")[0]
    J = _numerical_jacobian(lat, h, v, f_n)
    for j in range(9):
        scale = np.abs(J[:, j]).max()
        tol = 2e-8 if j == 6 else 1e-7 * scale + 1e-15
        assert np.abs(F[:, j] - J[:, j]).max() < tol, (j, F[:, j], J[:, j])


def test_moving_error_equations_at_rest_are_the_static_ones():
    for vertical in ("hold", "free"):
        F0, _ = error_dynamics(0.6, 10.0, vertical)
        g = float(earth.normal_gravity(0.6, 10.0))
        F1 = moving_error_dynamics([0.6], [10.0], np.zeros((1, 3)), [[0.0, 0.0, g]], vertical)[0]
        assert np.array_equal(F0, F1)


def test_step_matrices_are_the_exponential_and_its_integral():
    """Taylor series (12 terms) against ``expm`` of Van Loan's block matrix and Van Loan's
    noise integral, on the moving dynamics of ship-transit: to 1e-12 relative."""
    sc = load_scenario("ship-transit", duration="10min")
    veh = moving_vehicle(sc)
    t = np.array([0, 1, 2, 3]) * NS + 200 * NS
    base = mv.vehicle_base_steps(veh, t, "hold", sc.site.height_m)
    F = moving_error_dynamics(base.lat_rad, base.height_m, base.vel_n, base.f_n, "hold")
    a = an.active_states("hold")
    Fa = F[:, a[:, None], a[None, :]]
    Phi, Psi = mv.step_matrices(Fa, 1.0)
    Qc = np.diag([1e-12] * 3 + [1e-10] * 2 + [0.0] * 2)
    Qd = mv.noise_steps(Fa, Qc, 1.0)
    n = len(a)
    for k in range(len(Fa)):
        blk = np.zeros((2 * n, 2 * n))
        blk[:n, :n] = Fa[k]
        blk[:n, n:] = np.eye(n)
        e = scipy.linalg.expm(blk)
        assert_allclose(Phi[k], e[:n, :n], rtol=0, atol=1e-12 * np.abs(e[:n, :n]).max())
        assert_allclose(Psi[k], e[:n, n:], rtol=0, atol=1e-12 * np.abs(e[:n, n:]).max())
        q = van_loan_noise(Fa[k], Qc, 1.0)[1]
        assert_allclose(Qd[k], q, rtol=0, atol=1e-12 * np.abs(q).max())


# ------------------------------------------------------------------ the moving path
def test_a_calm_moored_ship_is_the_static_test_stand():
    """No sea, heading east: the vehicle's state is the site's exactly, so the moving
    path (per-step dynamics, VehicleTruth, the vehicle attitude) must give today's static
    model to rounding: the linear model (deterministic navgrade) and the covariance
    (every navgrade sigma and noise term) to 1e-8 relative."""
    st = load_scenario("navgrade", ["imu.lever_arm_m=[0,0,0]"], "20min")
    calm = load_scenario("navgrade", CALM, "20min")
    assert moving_vehicle(calm) is not None and moving_vehicle(st) is None
    a, b = an.run_linear_model(st), an.run_linear_model(calm)
    for x, y in ((a.north_m, b.north_m), (a.east_m, b.east_m)):
        assert np.abs(x - y).max() < 1e-8 * np.abs(x).max()
    t = np.arange(1, 1200, 7) * NS + 5_000_000          # off the grid: partial steps too
    ca = an.CovarianceTracker.from_scenario(st).position_covariances_enu(t)
    cb = an.CovarianceTracker.from_scenario(calm, moving_base=True).position_covariances_enu(t)
    assert np.abs(ca - cb).max() < 1e-8 * np.abs(ca).max()


def test_moving_covariance_of_a_random_bias_is_sigma2_times_responses2():
    """On ship-transit the tracker's covariance of a random constant gyro bias equals
    ``sigma^2 sum_i r_i r_i'`` with ``r_i`` the linear model's response to a bias of one
    unit on axis i (three separate runs of the moving-base model, less the run without a
    bias: the held vertical channel's heave error drives the model too): 1e-9 relative."""
    sigma = 0.01
    off = ["imu.gyro.bias_deg_h=[0,0,0]"]
    sc = load_scenario("ideal", ["vehicle.motion=transit", *off,
                                 f"imu.gyro.bias_sigma_deg_h={sigma}"], "15min")
    tr = an.CovarianceTracker.from_scenario(sc, moving_base=True)
    t = np.arange(60, 901, 60) * NS
    cov = tr.position_covariances_enu(t)
    expect = np.zeros_like(cov)

    def run(b):
        r = an.run_linear_model(load_scenario("ideal", ["vehicle.motion=transit",
                                                        f"imu.gyro.bias_deg_h={b}"], "15min"))
        k = np.searchsorted(r.t_ns, t)
        return np.stack([r.east_m[k], r.north_m[k]], axis=-1)

    e0 = run([0.0, 0.0, 0.0])
    for i in range(3):
        b = [0.0, 0.0, 0.0]
        b[i] = sigma
        e = run(b) - e0
        expect[:, :2, :2] += e[:, :, None] * e[:, None, :]
    assert np.abs(cov - expect).max() < 1e-9 * np.abs(expect).max()


#: polar-transit started 0.05 deg from the North Pole (5.6 km: crossed at 12 min) with
#: deterministic errors of each kind (navgrade's size), for a short crossing.
POLE_SETS = ["site.latitude_deg=89.95", "imu.gyro.bias_deg_h=[0.003,-0.002,0.0025]",
             "imu.gyro.scale_factor_ppm=[3,-2,4]", "imu.gyro.misalignment_arcsec.xz=-4",
             "imu.accel.bias_ug=[30,-20,25]", "imu.accel.scale_factor_ppm=[40,-30,50]"]


def test_the_linear_model_crosses_the_pole():
    """A track over the pole runs the Earth-frame model (rins_analytic.ecef; the ENU form
    is singular there) and equals the simulation in the contract's convention (latitude
    and longitude differences, nonlinear at the pole itself: the model converts its INS
    position exactly, as the INS's errors are computed). 40 min through the pole: measured
    E / N / radial 0.017 / 0.003 / 0.008 % of the peaks (bench_vehicle_analytic, 12 h:
    0.025 / 0.065 / 0.021 %); asserted 0.5 %, far below the 20 % by which the displacement
    and the contract's longitude difference part at the crossing."""
    r = _compare("polar-transit", POLE_SETS, "40min")
    for ax, (peak, rel) in r.items():
        assert peak > 1.0, (ax, peak)
        assert rel < 5e-3, (ax, rel)


def test_ecef_and_enu_models_agree_on_a_ship():
    """The two forms of the moving-base model are the same first-order equations: on
    ship-transit (navgrade's deterministic errors, 1 h) they differ by the ENU form's
    neglected radius derivatives (``e^2`` of terms ``v / R`` small) and the held channel's
    step-start values (module doc of rins_analytic.ecef); measured 6e-5 of the peak;
    asserted 2e-4."""
    sc = load_scenario("ship-transit", NOISE_OFF, "1h")
    a = an.run_linear_model(sc, frame="enu")
    b = an.run_linear_model(sc, frame="ecef")
    peak = max(np.abs(a.north_m).max(), np.abs(a.east_m).max())
    assert peak > 100.0
    assert np.abs(a.north_m - b.north_m).max() < 2e-4 * peak
    assert np.abs(a.east_m - b.east_m).max() < 2e-4 * peak
    assert_allclose(b.states[:, 0:3], a.states[:, 0:3], atol=2e-4 * np.abs(a.states[:, 0:3]).max())
    # the model chooses ENU here and ECEF over the pole
    assert_allclose(an.run_linear_model(sc).north_m, a.north_m, rtol=0, atol=0)


def test_gravity_gradient_in_ecef():
    """``Gamma`` (rins_analytic.ecef) against central differences of the INS's gravity
    ``-gamma(L, h) u`` through an exact ECEF-to-geodetic conversion, at the equator, mid
    latitude, near and at the pole: within 1e-7 of |Gamma| (the differences' truncation
    at +-50 m is ``(50 m / R)^2``, 6e-11)."""
    from rins_analytic.ecef import gravity_gradient_e

    def g_e(r):
        lat, lon, h = earth.geodetic_from_ecef(r)
        return -earth.normal_gravity(lat, h)[..., None] * earth.dcm_earth_n(lat, lon)[..., 2]

    for lat_deg, lon_deg, h in ((0.0, 10.0, 0.0), (36.0, 127.0, 30.0), (89.999, -40.0, 5.0),
                                (90.0, 0.0, 0.0)):
        lat, lon = np.radians(lat_deg), np.radians(lon_deg)
        r0 = earth.position_ecef(lat, lon, h)
        d = 50.0
        num = np.stack([(g_e(r0 + d * e) - g_e(r0 - d * e)) / (2 * d) for e in np.eye(3)],
                       axis=-1)
        gam = gravity_gradient_e(lat, lon, h)[0]
        assert np.abs(gam - num).max() < 1e-7 * np.abs(gam).max(), (lat_deg, gam - num)


def test_vehicle_attitude_enters_the_inputs():
    """The inputs' attitude is ``C_n_vehicle(t) C_vehicle_imu(t)``: on a rolling ship the
    block attitudes the covariance tracker uses are the vehicle's composed with the
    gimbal's (``VehicleState.rot_n_vehicle``)."""
    sc = load_scenario("ship-moored", duration="1min")
    veh = moving_vehicle(sc)
    from rins_analytic.block_noise import block_attitudes
    C = block_attitudes(sc.turntable.schedule(), sc.site, 100.0, 0, 10, veh)
    tm = (np.arange(10) * 10 + 5) * 1_000_000
    q_nv = veh.state(tm).rot_n_vehicle
    q_vi = sc.turntable.schedule().rot_vehicle_imu(tm)
    assert_allclose(C, quat_to_dcm(q_nv) @ quat_to_dcm(q_vi), atol=1e-14)
    assert np.abs(quat_to_dcm(q_nv) - np.eye(3)).max() > 1e-2      # the ship does roll


# ------------------------------------------------------------------ against the simulation
def _compare(name, sets, duration):
    sc = load_scenario(name, sets, duration)
    sim = batch.simulate(sc)
    lin = an.run_linear_model(sc)
    k = np.searchsorted(lin.t_ns, sim.t_ns)
    assert np.array_equal(lin.t_ns[k], sim.t_ns)
    out = {}
    for ax, a, b in (("E", lin.east_m, sim.errors.lon_error_m),
                     ("N", lin.north_m, sim.errors.lat_error_m),
                     ("radial", lin.radial_m, sim.errors.radial_error_m)):
        b = np.asarray(b)
        out[ax] = (np.abs(b).max(), np.abs(a[k] - b).max() / np.abs(b).max())
    return out


@pytest.mark.parametrize("name", ["ship-moored", "ship-transit"])
def test_linear_model_equals_simulation_on_a_ship_1h(name):
    """Every deterministic error of navgrade, 1 h: the residual is the linearisation,
    second order in the error (``dlat max(tan L, 1/tan L)``, 1e-4 relative per term for
    the 600 m errors here) plus the simulation's floor; measured <= 0.021 % of each
    axis' peak; asserted 0.1 %."""
    r = _compare(name, NOISE_OFF, "1h")
    for ax, (peak, rel) in r.items():
        assert peak > 100.0, (ax, peak)
        assert rel < 1e-3, (name, ax, rel)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["ship-moored", "ship-transit"])
def test_linear_model_equals_simulation_on_a_ship_24h(name):
    """Issue 13's figure: within 1 % of the peak over 24 h (measured, E / N / radial:
    ship-transit 0.054 / 0.099 / 0.053 %, ship-moored 0.043 / 0.197 / 0.043 %)."""
    r = _compare(name, NOISE_OFF, None)
    for ax, (_, rel) in r.items():
        assert rel < 1e-2, (name, ax, rel)


def test_lever_arm_enters_the_linear_model():
    """``ideal`` with a 0.3/-0.2/0.4 m lever arm, 1 h: the only error is the lever-arm
    specific force of the turning gimbal (0.9 m radial peak). The model takes it from the
    simulator's own truth and places its velocity steps within the grid step (first
    moments); residual measured 0.08 % (0.7 mm: the INS's own floor, 0.3 mm, and the
    moments' second order), asserted 0.5 %. Without the moments it was 8 %, without the
    lever arm 100 %."""
    r = _compare("ideal", ["imu.lever_arm_m=[0.3,-0.2,0.4]"], "1h")
    assert r["radial"][0] > 0.5
    for ax, (_, rel) in r.items():
        assert rel < 5e-3, (ax, rel)


def test_analyze_runs_on_a_ship():
    """``analyze`` on a moving vehicle: the moving-base linear model, the covariance with
    the moving-base dynamics, no closed form (a note says why)."""
    from rins_tools.commands.analyze import analyze

    a = analyze(load_scenario("ship-moored", duration="10min"), with_ms=False)
    rows = dict(a.rows)
    assert "vehicle.motion moored" in rows["closed form note"]
    assert a.sigma is not None and a.sigma.north_m[-1] > 0
    assert np.isfinite(a.linear.north_m).all()


def test_analyze_runs_over_the_pole():
    """``analyze`` on a track over the pole: finite position errors from the Earth-frame
    model through the crossing, and the 1-sigma row says why it is not computed (the
    tracker's moving-base model is the ENU form) instead of failing."""
    from rins_tools.commands.analyze import analyze

    sc = load_scenario("polar-transit", POLE_SETS + ["imu.gyro.arw_deg_rth=0.001"], "20min")
    a = analyze(sc, with_ms=False)
    rows = dict(a.rows)
    assert a.sigma is None and "not computed" in rows["1-sigma lat / lon error"]
    assert np.isfinite(a.linear.north_m).all() and np.isfinite(a.linear.east_m).all()
    assert np.abs(a.linear.north_m).max() > 1.0


def test_linear_unit_inputs_equal_the_imu_model_on_a_ship():
    """The tracker's unit-constant inputs on a moving vehicle in their linear form
    (rins_analytic.inputs.linear_unit_inputs, one truth for all 24) equal those of the 24
    unit IMU models run sample by sample (NavErrorInputs) on ship-transit, 10 min: measured
    4e-11 of each input's largest step, asserted 1e-9 (the models form ``measured - true``
    as a difference of increments, the linear form the error directly); the block
    attitudes are block_noise's."""
    sc = load_scenario("ship-transit", duration="10min")
    tr = an.CovarianceTracker.from_scenario(sc, moving_base=True)
    assert tr._unit_A is not None and len(tr._inputs) == 24
    u, C = tr._moving_inputs(0, 600 * tr.m)
    ref = np.stack([src.steps(0, 600) for src in tr._inputs], axis=-1)
    scale = np.abs(ref).max(axis=(0, 1))
    assert np.all(scale > 0)
    assert (np.abs(u - ref).max(axis=(0, 1)) <= 1e-9 * scale).all()
    from rins_analytic.block_noise import block_attitudes
    assert_allclose(C, block_attitudes(tr._schedule, sc.site, tr.rate_hz, 0, 600 * tr.m,
                                       tr._vehicle), rtol=0, atol=1e-15)


def test_published_ship_covariance_is_the_last_grid_steps():
    """On a ship the tracker publishes (``__call__``) the covariance of the last 1 s grid
    step at or before the stamp (on_grid): equal to the exact tracker's at the grid
    stamps (to rounding), the same for every stamp within a step, in any order of
    calls that does not go back; the static vehicle stays exact off the grid."""
    sc = load_scenario("ship-transit", duration="20min")
    pub = an.CovarianceTracker.from_scenario(sc, moving_base=True)
    exact = an.CovarianceTracker.from_scenario(sc, moving_base=True)
    exact.on_grid = False
    assert pub.on_grid and not an.CovarianceTracker.from_scenario(sc).on_grid
    grid = np.array([1, 59, 60, 61, 300, 1199]) * NS
    ce = exact.position_covariances_enu(grid)
    for k, t in enumerate(grid):
        cov, kind = pub(int(t))
        assert_allclose(cov, ce[k], rtol=1e-10)
        assert kind == pub.covariance_type
        # a stamp within the step: the same value
        assert_allclose(pub(int(t) + 500_000_000)[0], ce[k], rtol=1e-10)
    assert_allclose(pub.position_covariances_enu(grid[-1:] + 999_000_000), ce[-1:], rtol=1e-10)
    with pytest.raises(ValueError, match="back in time"):
        pub(10 * NS)


def test_ship_covariance_near_a_pole_keeps_the_static_tracker():
    """A track over a pole: the moving-base tracker is the ENU form, singular there; the
    published covariance is the static vehicle's, marked APPROXIMATED with the reason."""
    sc = load_scenario("polar-transit", ["imu.gyro.arw_deg_rth=0.001"], "6h")
    tr = an.CovarianceTracker.from_scenario(sc, moving_base=True)
    assert tr._vehicle is None and not tr.on_grid
    assert any("pole" in a for a in tr.approximations)
    assert tr.covariance_type == 1
    assert np.isfinite(tr.position_covariance_enu(3600 * NS)).all()
