"""Self-alignment at rest (``ins.alignment: gyrocompass``): coarse, then fine (ROS-free).

The INS is at a known position, at rest on average (a test stand, or a moored ship whose
sea-state roll, pitch, yaw and heave do not move the IMU horizontally), while the gimbal
runs its sequence. Over ``[t0, t0 + ins.alignment_s]`` it determines the attitude of the
IMU block from gravity and the Earth's rate alone; navigation starts from the result.

Frames: ``n`` ENU, ``b`` the IMU block (``rins_imu``), ``n0`` / ``b0`` the ENU and block
frames at ``t0`` frozen in inertial space. ``W`` = Earth rate, ``L`` latitude, ``g``
normal gravity, ``u = (0, cos L, sin L)`` the Earth's axis in ENU.

Coarse alignment, inertial frame, ``[t0, t0 + COARSE_FRACTION alignment_s]``
---------------------------------------------------------------------------
The textbook analytic coarse alignment (mean specific force and mean angular rate) fails
on a ship: the sea-state sway leaves a mean rate of (sway angle change) / T, about
0.2 deg/s over a minute in a moderate sea, fifty times the Earth rate. So the block's own
rotation is integrated first (gyros, the gimbal's turns included, no gimbal angle needed)
and gravity is observed in the inertially fixed frame ``b0`` (Silson 2011; Wu & Pan
2013):

    q_b0b(k) = q_b0b(k-1) exp(dtheta_k)                                          (A1)
    V_b0(t)  = sum_k C_b0b(k-1) (dv_k + dtheta_k x dv_k / 2)                     (A2)

At rest the same integral in ``n0`` is closed-form: ``n(t)`` turns about ``u`` at ``W``,
so with ``f_n = (0, 0, g)`` split into ``f_par = (u . f) u`` and ``f_perp``:

    V_n0(t) = f_par t + sin(W t) / W f_perp + (1 - cos(W t)) / W u x f_perp      (A3)

``V_n0(t) = C_n0b0 V_b0(t)`` at ``t1 = T_c / 2`` and ``t2 = T_c`` gives ``C_n0b0`` by
TRIAD (primary ``V(t1)``, secondary ``V(t1) x V(t2)``). Vertical heave velocity lies
along ``V`` and barely moves its direction. The block attitude at ``T_c``:

    C_nb(T_c) = R(u, W T_c)^T C_n0b0 C_b0b(T_c)                                   (A4)

Fine alignment, Kalman filter on zero velocity, ``[T_c, t0 + alignment_s]``
-------------------------------------------------------------------------
A strapdown of the block (:class:`~rins_ins.strapdown.Strapdown`, geodetic, height held)
runs from the coarse attitude at the known position with zero velocity. Every
``KF_STEP_S`` a filter with the psi-angle error state (``q_est = exp(psi) q_true``, the
convention of :func:`rins_common.rotation.small_angle_error`)

    x = (psi_E, psi_N, psi_U, dv_E, dv_N, b_g (3), b_a (3), S_g (9), S_a (9))

(``b_g``, ``b_a`` gyro and accelerometer biases in block axes; ``S_g``, ``S_a`` their
scale factor and misalignment matrices, row-major: sensor i reads an extra
``S_ij x_j``, the diagonal the scale factors, ``S_ij`` the contract's ``Gsf_ij`` /
``Asf_ij``) and the model (at rest, ENU; Titterton & Weston ch. 12, sign of psi reversed)

    psi' = -w_ie x psi + C_nb (b_g + S_g w_ib_b) + w_g,         w_g white, ARW^2  (F1)
    dv'  = psi x f_n - 2 w_ie x dv + C_nb (b_a + S_a f_b) + w_a,  w_a white, VRW^2 (F2)
    b_g' = w_bg,  b_a' = w_ba,  S_g' = 0,  S_a' = 0                               (F3)

with ``w_bg``, ``w_ba`` white, of densities ``drift^2 / alignment_s`` (the biases change
by ``ins.alignment_{gyro,accel}_bias_drift_*`` over the alignment: the warm-up; left out,
an accelerometer drifting by 4 ug in 10 min costs the moored ship 0.6 arcmin of heading),
and ``w_ib_b`` and ``f_b`` the block's rate and specific force over the step (the sums
of the increments over it: the gimbal's turns, the ship's sway, gravity). The turns
multiply the gyro's scale factors and misalignments (180 deg at 5 arcsec tips the block
by 16 arcsec per turn), the sway rectifies them into a drift (``C_nb`` and ``w_ib_b``
oscillate together), and gravity turning in the block under sway and turns reads the
accelerometer's: left out, each corrupts the heading while the filter reports too small
a 1-sigma. Turns about horizontal axes show their effect in the tilt, which calibrates
them in part (the way a rotational INS calibrates itself). The inputs of a step are
sums over its samples of ``C_nb`` times the increments (:func:`step_sums`, ``C_nb`` the
strapdown's block attitude at mid-sample), so the correlation of the attitude with the
sway inside a step is kept.

The filter (horizontal rows of (F2); ``psi x f_n = (g psi_N, -g psi_E, 0)``) takes the
strapdown's horizontal velocity as the measurement of ``dv`` (the true velocity is zero;
what the ship's motion and the unmodelled terms leave is measurement noise of 1-sigma
``ins.alignment_velocity_sigma_m_s``) and feeds ``psi`` and ``dv`` back into the
strapdown (closed loop); the bias and matrix estimates stay in the filter and are not
applied to navigation.

What limits the heading (the textbook gyrocompass limit): ``psi_E`` is held by the
velocity measurement, so (F1) balances ``W cos L psi_U = eps_E`` with ``eps_E`` the east
gyro drift (the east row of ``C_nb b_g``, averaged over the alignment), and the angle
random walk leaves ``ARW / sqrt(T)`` of the east rate unknown after ``T`` seconds:

    sigma_psiU = sqrt(eps_E^2 + ARW^2 / T) / (W cos L)                            (F4)

Times: the alignment occupies ``[t0, t_end]``, ``t_end`` the first sample stamp at or
after ``t0 + alignment_s``; navigation starts there (docs/navigation.md, "Self-alignment").
Every decision is taken on absolute sample stamps, so any chunking of the samples gives
the same result bit for bit.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rins_common import earth
from rins_common.earth import OMEGA_IE
from rins_common.errors import UserError
from rins_common.jit import njit
from rins_common.rotation import (
    IDENTITY,
    dcm_to_quat,
    dcm_to_rpy,
    qmul_s,
    qnormalize_s,
    qrotate_s,
    qrotvec_s,
    quat_conj,
    quat_from_rotvec,
    quat_mul,
    quat_normalize,
    quat_to_dcm,
    quat_to_rotvec,
)
from rins_common.site import Site
from rins_common.timing import sample_index, sample_times_ns
from rins_common.units import ARCSEC, DEG, DEG_H, DEG_RTH, NS, PPM, UG, UG_RTHZ

from .config import (
    ALIGNMENT_GYROCOMPASS,
    ALIGNMENT_TRUTH,
    MECHANIZATION_GEODETIC,
    NAV_FRAME_BLOCK,
    VERTICAL_HOLD,
    InsConfig,
)
from .strapdown import NavState, Strapdown

#: ``ins.alignment`` values (declared with the key in :mod:`rins_ins.config`).
ALIGNMENT_MODES = (ALIGNMENT_TRUTH, ALIGNMENT_GYROCOMPASS)

#: Share of ``alignment_s`` given to the coarse (inertial-frame) alignment.
COARSE_FRACTION = 0.1
#: Period of the fine-alignment filter's zero-velocity updates [s].
KF_STEP_S = 1.0
#: Highest |latitude| at which the Earth's horizontal rate still gives a heading [deg].
MAX_LATITUDE_DEG = 85.0

#: Filter prior of the coarse attitude (E, N tilt; U heading) [rad] and of the velocity
#: error [m/s]: generous bounds of the coarse alignment's errors (docs/navigation.md).
PRIOR_TILT_RAD = 1e-3
PRIOR_HEADING_RAD = 2.0 * DEG
PRIOR_VELOCITY_M_S = 0.1

N_STATES = 29
I_PSI, I_DV, I_BG, I_BA = slice(0, 3), slice(3, 5), slice(5, 8), slice(8, 11)
I_SG, I_SA = slice(11, 20), slice(20, 29)
_H = np.zeros((2, N_STATES))
_H[0, 3] = _H[1, 4] = 1.0


@dataclass(frozen=True)
class AlignmentResult:
    """What the alignment delivers at its end, ``t_ns``.

    Attributes
    ----------
    t_ns : int
        End of the alignment [ns] (a sample stamp): navigation starts here.
    rot_n_imu : (4,)
        Aligned block attitude rins_imu -> ENU.
    vel_n : (3,)
        Velocity estimate ENU [m/s] (vertical 0).
    cov : (5, 5)
        Filter covariance of ``(psi_E, psi_N, psi_U, dv_E, dv_N)`` [rad^2, rad m/s, m^2/s^2].
    coarse_rot_n_imu : (4,)
        Block attitude of the coarse alignment at its end (diagnostics).
    gyro_bias_rad_s, accel_bias_m_s2 : (3,)
        Filter estimates of the block biases (not applied to navigation).
    """

    t_ns: int
    rot_n_imu: NDArray
    vel_n: NDArray
    cov: NDArray
    coarse_rot_n_imu: NDArray
    gyro_bias_rad_s: NDArray
    accel_bias_m_s2: NDArray

    @property
    def sigma_psi_rad(self) -> NDArray:
        """Filter 1-sigma of the attitude error (E, N, U) [rad]."""
        return np.sqrt(np.diag(self.cov)[:3])


def check_site(site: Site) -> None:
    """Gyrocompassing needs the Earth's horizontal rate: |latitude| <= 85 deg, else
    :class:`UserError` (exit 2)."""
    if abs(site.latitude_deg) > MAX_LATITUDE_DEG:
        raise UserError(f"ins.alignment: gyrocompass at site.latitude_deg {site.latitude_deg:g}: "
                        f"the horizontal Earth rate vanishes; allowed |latitude| <= "
                        f"{MAX_LATITUDE_DEG:g} deg (or ins.alignment: truth)")


def textbook_heading_sigma_rad(latitude_deg: float, east_bias_deg_h: float,
                               arw_deg_rth: float, duration_s: float) -> float:
    """Gyrocompass heading limit (F4), 1-sigma [rad]: east drift and angle random walk over
    ``W cos L``."""
    w_cos = OMEGA_IE * np.cos(latitude_deg * DEG)
    rate = np.hypot(east_bias_deg_h * DEG_H, arw_deg_rth * DEG_RTH / np.sqrt(duration_s))
    return float(rate / w_cos)


# -- coarse alignment -------------------------------------------------------------------

@njit
def _inertial_kernel(dth: NDArray, dv: NDArray, q: NDArray, vel: NDArray, out: NDArray
                     ) -> None:
    """(A1-A2) over N samples; ``q`` (4,) and ``vel`` (3,) carried in place, ``out`` (N, 3)
    gets ``V_b0`` after each sample."""
    e = np.empty(4)
    qn = np.empty(4)
    r = np.empty(3)
    for k in range(dth.shape[0]):
        a0, a1, a2 = dth[k, 0], dth[k, 1], dth[k, 2]
        b0, b1, b2 = dv[k, 0], dv[k, 1], dv[k, 2]
        s0 = b0 + 0.5 * (a1 * b2 - a2 * b1)
        s1 = b1 + 0.5 * (a2 * b0 - a0 * b2)
        s2 = b2 + 0.5 * (a0 * b1 - a1 * b0)
        qrotate_s(q, s0, s1, s2, r)
        vel[0] += r[0]
        vel[1] += r[1]
        vel[2] += r[2]
        out[k, 0], out[k, 1], out[k, 2] = vel[0], vel[1], vel[2]
        qrotvec_s(a0, a1, a2, e)
        qmul_s(q, e, qn)
        qnormalize_s(qn)
        q[:] = qn


def earth_axis_n(lat_rad: float) -> NDArray:
    """Unit Earth axis ``u = (0, cos L, sin L)`` in ENU."""
    return np.array([0.0, np.cos(lat_rad), np.sin(lat_rad)])


def rest_velocity_n0(lat_rad: float, g: float, t_s: float) -> NDArray:
    """(A3): integral of the specific force of a point at rest over ``[0, t_s]``, in the
    inertially frozen ENU frame of time 0 [m/s]."""
    u = earth_axis_n(lat_rad)
    f = np.array([0.0, 0.0, g])
    f_par = (u @ f) * u
    f_perp = f - f_par
    wt = OMEGA_IE * t_s
    return (f_par * t_s + np.sin(wt) / OMEGA_IE * f_perp
            + (1.0 - np.cos(wt)) / OMEGA_IE * np.cross(u, f_perp))


def earth_rotation(lat_rad: float, t_s: float) -> NDArray:
    """``C_n0n(t)`` (3, 3): ENU of time ``t_s`` into the frozen ENU of time 0."""
    return quat_to_dcm(quat_from_rotvec(earth_axis_n(lat_rad) * OMEGA_IE * t_s))


def triad(a1: ArrayLike, a2: ArrayLike, r1: ArrayLike, r2: ArrayLike) -> NDArray:
    """Rotation ``C`` (3, 3) with ``r ~ C a`` (TRIAD: ``a1 -> r1`` exactly, the plane of
    ``a1, a2`` onto that of ``r1, r2``)."""
    def frame(v1: NDArray, v2: NDArray) -> NDArray:
        e1 = v1 / np.linalg.norm(v1)
        e2 = np.cross(v1, v2)
        e2 /= np.linalg.norm(e2)
        return np.column_stack([e1, e2, np.cross(e1, e2)])
    return frame(np.asarray(r1, float), np.asarray(r2, float)) @ \
        frame(np.asarray(a1, float), np.asarray(a2, float)).T


def coarse_attitude(lat_rad: float, g: float, t1_s: float, t2_s: float, v1_b0: ArrayLike,
                    v2_b0: ArrayLike, rot_b0_b: ArrayLike) -> NDArray:
    """(A3-A4): the block attitude ``rot_n_imu`` (4,) at ``t2_s`` after the start, from the
    block-frame velocity integrals ``V_b0`` at ``t1_s`` and ``t2_s`` and ``q_b0b(t2_s)``."""
    c_n0b0 = triad(v1_b0, v2_b0, rest_velocity_n0(lat_rad, g, t1_s),
                   rest_velocity_n0(lat_rad, g, t2_s))
    c_nb = earth_rotation(lat_rad, t2_s).T @ c_n0b0 @ quat_to_dcm(rot_b0_b)
    return quat_normalize(dcm_to_quat(c_nb))


# -- fine alignment: the filter ---------------------------------------------------------

@dataclass(frozen=True)
class FilterModel:
    """Noise and prior of the fine-alignment filter (SI units), from :class:`InsConfig`."""

    gyro_bias_rad_s: float
    accel_bias_m_s2: float
    arw_rad_rts: float
    vrw_m_s_rts: float
    velocity_sigma_m_s: float
    gyro_scale_factor: float = 0.0
    gyro_misalignment_rad: float = 0.0
    accel_scale_factor: float = 0.0
    accel_misalignment_rad: float = 0.0
    gyro_bias_drift_rad_s: float = 0.0
    accel_bias_drift_m_s2: float = 0.0
    duration_s: float = 1.0

    @classmethod
    def from_config(cls, config: InsConfig) -> FilterModel:
        return cls(config.alignment_gyro_bias_sigma_deg_h * DEG_H,
                   config.alignment_accel_bias_sigma_ug * UG,
                   config.alignment_arw_deg_rth * DEG_RTH,
                   config.alignment_vrw_ug_rthz * UG_RTHZ,
                   config.alignment_velocity_sigma_m_s,
                   config.alignment_gyro_scale_factor_sigma_ppm * PPM,
                   config.alignment_gyro_misalignment_sigma_arcsec * ARCSEC,
                   config.alignment_accel_scale_factor_sigma_ppm * PPM,
                   config.alignment_accel_misalignment_sigma_arcsec * ARCSEC,
                   config.alignment_gyro_bias_drift_deg_h * DEG_H,
                   config.alignment_accel_bias_drift_ug * UG,
                   config.alignment_s)

    def prior(self) -> NDArray:
        """Initial covariance (29, 29) at the end of the coarse alignment."""
        def matrix(scale: float, misalignment: float) -> NDArray:
            m = np.full((3, 3), misalignment)
            np.fill_diagonal(m, scale)
            return m.ravel()
        sig = np.r_[PRIOR_TILT_RAD, PRIOR_TILT_RAD, PRIOR_HEADING_RAD,
                    PRIOR_VELOCITY_M_S, PRIOR_VELOCITY_M_S,
                    np.full(3, self.gyro_bias_rad_s), np.full(3, self.accel_bias_m_s2),
                    matrix(self.gyro_scale_factor, self.gyro_misalignment_rad),
                    matrix(self.accel_scale_factor, self.accel_misalignment_rad)]
        return np.diag(np.maximum(sig, 1e-30) ** 2)


#: Length of the per-sample model inputs (:func:`step_sums`): ``C dt`` (9), ``C_i dtheta_j``
#: (27), ``C_i dv_j`` of the horizontal rows (18).
N_SUMS = 54


def step_sums(c_nb: NDArray, dt_s: NDArray, dtheta_b: NDArray, dv_b: NDArray) -> NDArray:
    """Per-sample terms (M, 54) whose sums over a step are the model's inputs.

    ``c_nb`` (M, 3, 3) block attitude at mid-sample, ``dt_s`` (M,) [s], ``dtheta_b``,
    ``dv_b`` (M, 3) block increments: ``C dt``, ``C[:, i] dtheta_j`` and
    ``C[:2, i] dv_j``. Summed over the samples of a step they are the integrals of
    (F1-F2)'s input columns, the correlation of ``C_nb`` with the sway's rate and force
    inside the step included (a product of step means would miss the rectified part).
    """
    m = len(dt_s)
    cw = c_nb[:, :, :, None] * dtheta_b[:, None, None, :]          # (M, 3, 3, 3)
    cf = c_nb[:, :2, :, None] * dv_b[:, None, None, :]             # (M, 2, 3, 3)
    return np.concatenate([(c_nb * dt_s[:, None, None]).reshape(m, 9), cw.reshape(m, 27),
                           cf.reshape(m, 18)], axis=1)


def transition(lat_rad: float, g: float, dt_s: float, sums: NDArray
               ) -> tuple[NDArray, NDArray]:
    """``(F, Phi)`` of (F1-F3) over one step: ``F`` (29, 29) continuous, its inputs the
    step's means (``sums`` (54,) of :func:`step_sums` over the step, divided by ``dt_s``);
    ``Phi`` its exponential to third order (the chains are at most three long,
    ``S_g -> psi -> dv``; ``|F dt|`` exceeds one only in the velocity rows, which
    enter linearly)."""
    mean = np.asarray(sums, dtype=float) / dt_s
    c_nb = mean[:9].reshape(3, 3)
    w = OMEGA_IE * earth_axis_n(lat_rad)
    wx = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    F = np.zeros((N_STATES, N_STATES))
    F[I_PSI, I_PSI] = -wx
    F[I_PSI, I_BG] = c_nb
    F[3, 1], F[4, 0] = g, -g                              # psi x f_n, horizontal rows
    F[I_DV, I_DV] = -2.0 * wx[:2, :2]
    F[I_DV, I_BA] = c_nb[:2]
    F[I_PSI, I_SG] = mean[9:36].reshape(3, 9)
    F[I_DV, I_SA] = mean[36:54].reshape(2, 9)
    Fd = F * dt_s
    return F, np.eye(N_STATES) + Fd + Fd @ Fd / 2.0 + Fd @ Fd @ Fd / 6.0


def propagate(P: NDArray, x: NDArray, lat_rad: float, g: float, dt_s: float,
              sums: NDArray, model: FilterModel) -> tuple[NDArray, NDArray]:
    """Prediction over one step of ``dt_s`` [s] with the step's ``sums`` (54,)."""
    F, phi = transition(lat_rad, g, dt_s, sums)
    Qd = discrete_noise(F, process_noise(model), dt_s)
    return phi @ P @ phi.T + Qd, phi @ x


def process_noise(model: FilterModel) -> NDArray:
    """The filter's white-noise spectral densities (29, 29), diagonal: ARW and VRW on
    (F1-F2), the biases' drift over the alignment (warm-up) as random walks of that size."""
    qc = np.zeros(N_STATES)
    qc[I_PSI] = model.arw_rad_rts ** 2
    qc[I_DV] = model.vrw_m_s_rts ** 2
    qc[I_BG] = model.gyro_bias_drift_rad_s ** 2 / model.duration_s
    qc[I_BA] = model.accel_bias_drift_m_s2 ** 2 / model.duration_s
    return np.diag(qc)


def discrete_noise(F: NDArray, Qc: NDArray, dt_s: float) -> NDArray:
    """``Qd`` of a step (second order in ``F dt``)."""
    return Qc * dt_s + (F @ Qc + Qc @ F.T) * dt_s ** 2 / 2.0


def measure(P: NDArray, x: NDArray, z: NDArray, model: FilterModel
            ) -> tuple[NDArray, NDArray]:
    """Zero-velocity update with ``z`` (2,) the strapdown's horizontal velocity [m/s]
    (Joseph form)."""
    R = np.eye(2) * model.velocity_sigma_m_s ** 2
    S = _H @ P @ _H.T + R
    K = np.linalg.solve(S, _H @ P).T
    x = x + K @ (z - _H @ x)
    IKH = np.eye(N_STATES) - K @ _H
    return IKH @ P @ IKH.T + K @ R @ K.T, x


def predicted_covariance(site: Site, config: InsConfig,
                         rot_n_imu_at: Callable[[NDArray], NDArray], rate_hz: float,
                         t0_ns: int = 0) -> NDArray:
    """The filter's covariance (29, 29) at the end of alignment without running it: the
    recursion of :class:`Aligner` on given block attitudes.

    The filter's covariance does not depend on the measurements, only on the block's
    attitude, rate and specific force (the gimbal's sequence, the sway), so a model that
    knows them gets the same 1-sigma (what ``rins_tools.emulated_ins`` seeds the INS
    covariance with). The increments are those of the attitudes (plus the Earth's rate)
    and of gravity.

    Parameters
    ----------
    site, config
        As for :class:`Aligner`.
    rot_n_imu_at : callable
        Block attitude ``rot_n_imu`` (M, 4) at int64 stamps (M,) [ns], e.g. the site's
        vehicle attitude times the schedule's gimbal attitude.
    rate_hz : float
        IMU sample rate [Hz] (the stamps ``round(k 1e9 / rate_hz)``).
    t0_ns : int
        Start of the alignment [ns].
    """
    model = FilterModel.from_config(config)
    P, x = model.prior(), np.zeros(N_STATES)
    for lat, g, dt_s, sums in filter_steps(site, config, rot_n_imu_at, rate_hz, t0_ns):
        P, x = propagate(P, x, lat, g, dt_s, sums, model)
        P, x = measure(P, x, x[I_DV], model)
    return P


def filter_steps(site: Site, config: InsConfig, rot_n_imu_at: Callable[[NDArray], NDArray],
                 rate_hz: float, t0_ns: int = 0):
    """The fine-alignment filter's steps on given block attitudes (as
    :func:`predicted_covariance`): ``(lat_rad, g, dt_s, sums)`` per step, the arguments
    of :func:`propagate` (the increments those of the attitudes plus the Earth's rate, and
    of gravity)."""
    lat, g = site.lat_rad, float(earth.normal_gravity(site.lat_rad, site.height_m))
    t_c = phase_times_ns(config, t0_ns)[0]
    steps = np.r_[np.int64(t_c), fine_step_times_ns(config, t_c, t0_ns)]
    # the IMU stamps from the last one <= the coarse end to the first one >= the end
    t = sample_times_ns(rate_hz, max(sample_index(rate_hz, int(steps[0])), 0),
                        sample_index(rate_hz, int(steps[-1]) - 1) + 2)
    q = quat_normalize(rot_n_imu_at(t))
    c = quat_to_dcm(q)
    c_mid = 0.5 * (c[:-1] + c[1:])
    dt = np.diff(t) / NS
    w_n = OMEGA_IE * earth_axis_n(lat)
    dth = quat_to_rotvec(quat_mul(quat_conj(q[:-1]), q[1:])) \
        + np.einsum("kji,j->ki", c_mid, w_n) * dt[:, None]
    dv = np.einsum("kji,j->ki", c_mid, np.array([0.0, 0.0, g])) * dt[:, None]
    cum = np.vstack([np.zeros(N_SUMS), np.cumsum(step_sums(c_mid, dt, dth, dv), axis=0)])
    idx = np.searchsorted(t, steps, side="left")
    for k in range(len(steps) - 1):
        yield lat, g, (t[idx[k + 1]] - t[idx[k]]) / NS, cum[idx[k + 1]] - cum[idx[k]]


def actual_covariance(site: Site, config: InsConfig,
                      rot_n_imu_at: Callable[[NDArray], NDArray], rate_hz: float,
                      P0: NDArray, Qc: NDArray, M0: NDArray, t0_ns: int = 0
                      ) -> tuple[NDArray, NDArray]:
    """Covariance analysis of the filter's *actual* error at the end of alignment.

    The filter runs with its own model (:class:`FilterModel`: its priors and noise, its
    gains); the sensor's true statistics may differ (a covariance of what the errors are
    across units, rather than of what the filter assumes). Its estimation error
    ``e = x_hat - x`` obeys ``e+ = (I - K H)(Phi e - w)`` with the filter's gains ``K``, so

        P_e+ = (I - K H)(Phi P_e Phi' + Qd_true)(I - K H)'      (the velocity measurement
        M+   = (I - K H) Phi M                                   is exact at rest)

    with ``M = cov(e, c)`` the covariance with constants ``c`` of the true error (constant,
    so independent of the noise): ``M0 = cov(e0, c)``, e.g. ``-cov(x_c, c)`` on the bias and
    matrix states (the filter starts from zero estimates).

    Parameters
    ----------
    site, config, rot_n_imu_at, rate_hz, t0_ns
        As :func:`predicted_covariance`.
    P0 : (29, 29)
        True covariance of the error at the coarse end.
    Qc : (29, 29)
        True white-noise spectral densities (as :func:`process_noise`).
    M0 : (29, nc)
        ``cov(e0, c)``.

    Returns
    -------
    P_e : (29, 29)
        Covariance of the actual error at the end.
    M : (29, nc)
        Its covariance with ``c``.
    """
    model = FilterModel.from_config(config)
    Qf = process_noise(model)
    R = np.eye(2) * model.velocity_sigma_m_s ** 2
    P = model.prior()
    Pe, M = np.array(P0, dtype=float), np.array(M0, dtype=float)
    eye = np.eye(N_STATES)
    for lat, g, dt_s, sums in filter_steps(site, config, rot_n_imu_at, rate_hz, t0_ns):
        F, phi = transition(lat, g, dt_s, sums)
        P = phi @ P @ phi.T + discrete_noise(F, Qf, dt_s)
        Pe = phi @ Pe @ phi.T + discrete_noise(F, Qc, dt_s)
        M = phi @ M
        K = np.linalg.solve(_H @ P @ _H.T + R, _H @ P).T
        IKH = eye - K @ _H
        P = IKH @ P @ IKH.T + K @ R @ K.T
        Pe = IKH @ Pe @ IKH.T
        M = IKH @ M
    return Pe, M


def phase_times_ns(config: InsConfig, t0_ns: int = 0) -> tuple[int, int]:
    """Nominal ends of the coarse phase and of the alignment [ns] (the actual ends are the
    first sample stamps at or after them)."""
    t_c = t0_ns + int(round(COARSE_FRACTION * config.alignment_s * NS))
    return t_c, t0_ns + int(round(config.alignment_s * NS))


def fine_step_times_ns(config: InsConfig, t_coarse_ns: int, t0_ns: int = 0) -> NDArray:
    """Nominal stamps of the filter's updates after the coarse end ``t_coarse_ns``; the
    last one is the end of the alignment."""
    t_end = phase_times_ns(config, t0_ns)[1]
    step = int(round(KF_STEP_S * NS))
    t = np.arange(t_coarse_ns + step, t_end, step, dtype=np.int64)
    return np.append(t, np.int64(t_end))


# -- the aligner ------------------------------------------------------------------------

class Aligner:
    """Coarse and fine alignment over a stream of block increments (chunk-invariant).

    Parameters
    ----------
    site : Site
        The known position (and height reference).
    config : InsConfig
        ``alignment_s`` and the filter's ``alignment_*`` keys.
    t0_ns : int
        Start of the alignment [ns].
    position : (lat_rad, lon_rad, height_m), optional
        The known position, default the site's.
    """

    def __init__(self, site: Site, config: InsConfig, t0_ns: int = 0,
                 position: tuple[float, float, float] | None = None):
        check_site(site)
        self.site = site
        self.config = config
        self.model = FilterModel.from_config(config)
        self.position = position or (site.lat_rad, site.lon_rad, site.height_m)
        self.g = float(earth.normal_gravity(self.position[0], self.position[2]))
        self.t0_ns = int(t0_ns)
        t_c, self.t_end_nominal = phase_times_ns(config, self.t0_ns)
        self._t1_nominal = self.t0_ns + (t_c - self.t0_ns) // 2
        self._tc_nominal = t_c
        self._t_ns = self.t0_ns
        self._q = IDENTITY.copy()
        self._v = np.zeros(3)
        self._v1: tuple[int, NDArray] | None = None
        self.core: Strapdown | None = None
        self._steps: NDArray | None = None
        self._j = 0
        self._P = self.model.prior()
        self._x = np.zeros(N_STATES)
        self._c_prev = np.eye(3)
        self.coarse_rot_n_imu: NDArray | None = None
        self.result: AlignmentResult | None = None

    @property
    def done(self) -> bool:
        """True once the alignment has ended (:attr:`result` is set)."""
        return self.result is not None

    @property
    def t_ns(self) -> int:
        return self._t_ns

    def update(self, t_ns: ArrayLike, dtheta_b: ArrayLike, dv_b: ArrayLike) -> int:
        """Consume block samples; return how many were used (fewer than N once it ends).

        ``t_ns`` (N+1,) interval boundaries, ``t_ns[0]`` the current time; ``dtheta_b``,
        ``dv_b`` (N, 3) block increments [rad], [m/s].
        """
        t = np.asarray(t_ns, dtype=np.int64)
        dth = np.ascontiguousarray(dtheta_b, dtype=float).reshape(-1, 3)
        dv = np.ascontiguousarray(dv_b, dtype=float).reshape(-1, 3)
        used = 0
        while used < len(dth) and not self.done:
            if self.core is None:
                n = self._coarse(t[used:], dth[used:], dv[used:])
            else:
                n = self._fine(t[used:], dth[used:], dv[used:])
            used += n
        return used

    def _coarse(self, t: NDArray, dth: NDArray, dv: NDArray) -> int:
        """(A1-A2) up to the coarse end, then (A3-A4) and the fine phase's start."""
        n = min(int(np.searchsorted(t, self._tc_nominal, side="left")), len(dth))
        out = np.empty((n, 3))
        _inertial_kernel(dth[:n], dv[:n], self._q, self._v, out)
        if self._v1 is None:
            k1 = int(np.searchsorted(t, self._t1_nominal, side="left"))
            if 1 <= k1 <= n:
                self._v1 = (int(t[k1]), out[k1 - 1].copy())
        self._t_ns = int(t[n])
        if self._t_ns >= self._tc_nominal:
            self._start_fine()
        return n

    def _start_fine(self) -> None:
        t1_ns, v1 = self._v1 if self._v1 is not None else (self._t_ns, self._v)
        lat, lon, h = self.position
        q_nb = coarse_attitude(lat, self.g, (t1_ns - self.t0_ns) / NS,
                               (self._t_ns - self.t0_ns) / NS, v1, self._v, self._q)
        self.coarse_rot_n_imu = q_nb
        cfg = replace(self.config, nav_frame=NAV_FRAME_BLOCK,
                      mechanization=MECHANIZATION_GEODETIC, vertical=VERTICAL_HOLD)
        self.core = Strapdown(NavState(t_ns=self._t_ns, lat_rad=lat, lon_rad=lon, height_m=h,
                                       vel_n=np.zeros(3), rot_n_b=q_nb), cfg, height_ref_m=h)
        self._steps = fine_step_times_ns(self.config, self._t_ns, self.t0_ns)
        self._c_prev = quat_to_dcm(q_nb)
        self._t_step_ns = self._t_ns
        self._sums = np.zeros(N_SUMS)
        if len(self._steps) == 0 or self._t_ns >= self.t_end_nominal:
            self._finish()

    def _fine(self, t: NDArray, dth: NDArray, dv: NDArray) -> int:
        """The strapdown to the next filter stamp, and the filter's step there."""
        target = int(self._steps[self._j])
        n = min(int(np.searchsorted(t, target, side="left")), len(dth))
        if n:
            out = self.core.update(t[:n + 1], dth[:n], dv[:n], out_t_ns=t[1:n + 1])
            c = quat_to_dcm(out.rot_n_b)
            c_mid = 0.5 * (np.concatenate([self._c_prev[None], c[:-1]]) + c)
            self._c_prev = c[-1]
            terms = step_sums(c_mid, np.diff(t[:n + 1]) / NS, dth[:n], dv[:n])
            # sequential sums from the carried ones: the same bits for any chunking
            self._sums = np.cumsum(np.vstack([self._sums, terms]), axis=0)[-1]
        self._t_ns = int(t[n])
        if self._t_ns >= target:
            self._filter_step()
            while self._j < len(self._steps) and self._steps[self._j] <= self._t_ns:
                self._j += 1
            if self._j >= len(self._steps) or self._t_ns >= self.t_end_nominal:
                self._finish()
        return n

    def _filter_step(self) -> None:
        """Predict, update on zero velocity, and feed psi and dv back (closed loop)."""
        st = self.core.state
        lat = self.position[0]
        dt = (self._t_ns - self._t_step_ns) / NS
        self._t_step_ns = self._t_ns
        self._P, self._x = propagate(self._P, self._x, lat, self.g, dt, self._sums,
                                     self.model)
        self._sums = np.zeros(N_SUMS)
        self._P, self._x = measure(self._P, self._x, st.vel_n[:2], self.model)
        psi = self._x[I_PSI].copy()
        q = quat_mul(quat_from_rotvec(-psi), st.rot_n_b)
        vel = st.vel_n.copy()
        vel[:2] -= self._x[I_DV]
        vel[2] = 0.0
        self._x[I_PSI] = 0.0
        self._x[I_DV] = 0.0
        self.core.reset(replace(st, vel_n=vel, rot_n_b=quat_normalize(q)))
        self._c_prev = quat_to_dcm(q)

    def _finish(self) -> None:
        st = self.core.state
        self.result = AlignmentResult(
            t_ns=self._t_ns, rot_n_imu=quat_normalize(st.rot_n_b), vel_n=st.vel_n.copy(),
            cov=self._P[:5, :5].copy(), coarse_rot_n_imu=self.coarse_rot_n_imu,
            gyro_bias_rad_s=self._x[I_BG].copy(), accel_bias_m_s2=self._x[I_BA].copy())


def aligned_state(result: AlignmentResult, config: InsConfig, rot_vehicle_imu: ArrayLike,
                  position: tuple[float, float, float]) -> NavState:
    """The navigator's initial state at the end of the alignment: the known position (plus
    ``initial_position_error_m``), the filter's velocity and attitude, in the navigated
    frame (the block, or the vehicle through the gimbal attitude ``rot_vehicle_imu``)."""
    rot = np.asarray(result.rot_n_imu, dtype=float)
    if config.nav_frame != NAV_FRAME_BLOCK:
        rot = quat_mul(rot, quat_conj(np.asarray(rot_vehicle_imu, dtype=float)))
    lat0, lon0, h0 = position
    de, dn, _du = (float(x) for x in config.initial_position_error_m)
    rm_h, rn_h = earth.principal_radii(lat0, h0)
    return NavState(t_ns=result.t_ns, lat_rad=float(lat0 + dn / float(rm_h)),
                    lon_rad=float(lon0 + de / (float(rn_h) * np.cos(lat0))), height_m=h0,
                    vel_n=np.asarray(result.vel_n, dtype=float).copy(),
                    rot_n_b=quat_normalize(rot))


def attitude_errors(rot_n_vehicle: ArrayLike, rot_n_vehicle_true: ArrayLike
                    ) -> tuple[float, float, float]:
    """Roll, pitch, heading errors (aligned - truth) [rad], as NavError computes them."""
    d = dcm_to_rpy(quat_to_dcm(rot_n_vehicle)) - dcm_to_rpy(quat_to_dcm(rot_n_vehicle_true))
    d = (d + np.pi) % (2.0 * np.pi) - np.pi
    return float(d[0]), float(d[1]), float(d[2])


@dataclass(frozen=True)
class AlignmentReport:
    """The alignment's outcome against the truth (what the summary and
    ``/rins/ins/alignment`` carry).

    Attributes
    ----------
    t_ns : int
        End of the alignment [ns].
    duration_s : float
        Its length [s] (from ``t0_ns``).
    rot_n_vehicle : (4,)
        Aligned vehicle attitude base_link -> ENU (block attitude un-rotated with the
        gimbal reading at ``t_ns``).
    roll_error_rad, pitch_error_rad, heading_error_rad : float
        Aligned - true (:func:`attitude_errors`); NaN without the truth.
    sigma_psi_rad : (3,)
        The filter's 1-sigma about E, N, U [rad].
    """

    t_ns: int
    duration_s: float
    rot_n_vehicle: NDArray
    roll_error_rad: float
    pitch_error_rad: float
    heading_error_rad: float
    sigma_psi_rad: NDArray


def alignment_report(result: AlignmentResult, rot_vehicle_imu: ArrayLike,
                     rot_n_vehicle_true: ArrayLike | None, t0_ns: int = 0) -> AlignmentReport:
    """The :class:`AlignmentReport` of ``result`` with the gimbal reading
    ``rot_vehicle_imu`` (4,) at its end and the true vehicle attitude there (None: unknown,
    the errors are NaN); ``t0_ns`` the alignment's start [ns]."""
    rot_n_vehicle = quat_normalize(quat_mul(np.asarray(result.rot_n_imu, dtype=float),
                                            quat_conj(np.asarray(rot_vehicle_imu, dtype=float))))
    errs = (math.nan,) * 3 if rot_n_vehicle_true is None else \
        attitude_errors(rot_n_vehicle, rot_n_vehicle_true)
    return AlignmentReport(t_ns=int(result.t_ns), duration_s=(result.t_ns - t0_ns) / NS,
                           rot_n_vehicle=rot_n_vehicle, roll_error_rad=errs[0],
                           pitch_error_rad=errs[1], heading_error_rad=errs[2],
                           sigma_psi_rad=result.sigma_psi_rad)


__all__ = ["ALIGNMENT_TRUTH", "ALIGNMENT_GYROCOMPASS", "ALIGNMENT_MODES", "Aligner",
           "AlignmentReport", "alignment_report",
           "AlignmentResult", "FilterModel", "aligned_state", "attitude_errors",
           "coarse_attitude", "predicted_covariance", "actual_covariance", "filter_steps",
           "process_noise", "discrete_noise", "textbook_heading_sigma_rad",
           "phase_times_ns", "fine_step_times_ns", "check_site"]
