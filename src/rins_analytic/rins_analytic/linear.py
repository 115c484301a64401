"""Linear error model of the moored RINS and its covariance (ROS-free).

The paper's eqs. (1)-(2) (Kim et al. 2018; Titterton & Weston ch. 12, "phi-angle"
form: errors expressed in the true ENU navigation frame), linearised about the
moored vehicle: velocity zero, specific force ``f_n = (0, 0, g)``, WGS-84 radii and
normal gravity from :mod:`rins_common.earth`.

State (errors are INS - truth)
------------------------------
``x = (phi_E, phi_N, phi_U, dv_E, dv_N, dv_U, dlat, dlon, dh)`` in rad, m/s, rad,
rad, m, with the attitude error defined by ``C_hat = (I - [phi x]) C`` (``C`` the true
``rot_n_imu``), so a small rotation ``phi`` of the computed navigation frame about
the true one.

Equations (``W`` = Earth rate, ``L`` latitude, ``M``/``N`` meridian/transverse radius
plus height, ``g`` normal gravity; ``eps_n = C delta_omega_b`` and
``nabla_n = C delta_f_b`` are the sensor errors, measured - true, rotated into ENU
with the *same* schedule the IMU uses)::

    phi'  = -w_ie x phi + d_w_in - eps_n                               (2)
        d_w_in = (-dv_N / M,  dv_E / N - W sinL dlat,  dv_E tanL / N + W cosL dlat)
    dv'   = f_n x phi - 2 w_ie x dv + nabla_n + dg                      (1)
        f_n x phi = (-g phi_N, g phi_E, 0),  dg = (0, 0, 2 g dh / R - dg/dL dlat)
    dlat' = dv_N / M,   dlon' = dv_E / (N cosL),   dh' = dv_U

(the terms of eq. (1)-(2) multiplied by the true velocity vanish at rest). With the
vertical channel held (``ins.vertical: hold``, the default) ``dv_U = dh = 0`` and the
model has seven states.

Discretisation
--------------
The input enters as the exact interval integral over each grid step of ``h`` seconds
(default 1 s): the sum of the per-sample navigation-frame error increments
``rot_n_imu(t_mid) * (measured - true increment)``. Over one step the state moves
exactly as ``x_{k+1} = Phi x_k + Gamma u_k`` with ``Phi = exp(F h)`` and
``Gamma = int_0^h exp(F s) ds G`` (Van Loan's block exponential), where ``u_k`` is the
step's mean input. The only approximation is that the input's shape *within* a step
is replaced by its mean: the error is the first moment of the deviation, of relative
size ``||F|| h * (rate of change of the input) h / 12``. ``||F||`` is the Schuler
frequency ``w_s = 1.24e-3 rad/s`` (the Earth-rate and Foucault terms are 17 and 29
times slower), so with h = 1 s and inputs switching only at whole seconds (yuan16)
or rotating at 12 deg/s (0.21 rad/s) inside turns the error is ``< 1.24e-3 * 0.21 /
12 = 2e-5`` of a step's contribution and does not accumulate secularly: far below
the 0.1 % the model is held to. Stops (constant input) are exact. Rotating a
sample's increment with the attitude at the sample's middle is accurate to
``(rate dt)^2 / 24 = 2e-7`` relative at 12 deg/s and 100 Hz.

Propagation is vectorised by diagonalising ``Phi = V diag(lambda) V^-1``: each mode
is a first-order recursion ``z_{k+1} = lambda z_k + (V^-1 Gamma u)_k`` run by
:func:`scipy.signal.lfilter` over a whole chunk, the state carried between chunks.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import scipy.linalg
import scipy.signal
from numpy.typing import ArrayLike, NDArray

from rins_common import earth
from rins_common.rotation import quat_rotate, skew
from rins_common.site import Site
from rins_common.units import ARCSEC, NMI, NS

if TYPE_CHECKING:
    from rins_imu_sim.config import ImuConfig

#: State names, in order.
STATE_NAMES: tuple[str, ...] = ("phi_e", "phi_n", "phi_u", "dv_e", "dv_n", "dv_u", "dlat",
                                "dlon", "dh")
PHI = slice(0, 3)
DV = slice(3, 6)
I_DLAT, I_DLON, I_DH, I_DVU = 6, 7, 8, 5
#: States that stay zero with the vertical channel held.
HELD_STATES: tuple[int, ...] = (I_DVU, I_DH)

VERTICAL_HOLD = "hold"
VERTICAL_FREE = "free"

#: NavSatFix covariance types (sensor_msgs/NavSatFix constants).
COVARIANCE_TYPE_UNKNOWN = 0
COVARIANCE_TYPE_APPROXIMATED = 1
COVARIANCE_TYPE_DIAGONAL_KNOWN = 2
COVARIANCE_TYPE_KNOWN = 3


# --------------------------------------------------------------------------- dynamics
def error_dynamics(lat_rad: float, height_m: float = 0.0, vertical: str = VERTICAL_HOLD
                   ) -> tuple[NDArray, NDArray]:
    """Continuous-time error dynamics ``x' = F x + G u`` of the moored INS.

    Parameters
    ----------
    lat_rad : float
        Geodetic latitude of the site [rad].
    height_m : float
        Height of the site [m].
    vertical : {"hold", "free"}
        ``hold``: ``dv_U`` and ``dh`` are held at zero (their rows and inputs are zero);
        ``free``: free-inertial vertical channel (unstable, time constant
        ``sqrt(R / 2g)`` = 9.5 min).

    Returns
    -------
    F : (9, 9) ndarray
        State matrix, states :data:`STATE_NAMES`.
    G : (9, 6) ndarray
        Input matrix for ``u = (eps_n [rad/s], nabla_n [m/s^2])``, the gyro and
        accelerometer errors (measured - true) in ENU.
    """
    if vertical not in (VERTICAL_HOLD, VERTICAL_FREE):
        raise ValueError(f"vertical must be {VERTICAL_HOLD!r} or {VERTICAL_FREE!r}, "
                         f"got {vertical!r}")
    w = earth.OMEGA_IE
    sl, cl, tl = math.sin(lat_rad), math.cos(lat_rad), math.tan(lat_rad)
    rm_h, rn_h = (float(r) for r in earth.principal_radii(lat_rad, height_m))
    g = float(earth.normal_gravity(lat_rad, height_m))
    w_ie = np.array([0.0, w * cl, w * sl])
    F = np.zeros((9, 9))
    # eq. (2): phi' = -w_in x phi + d_w_in - eps_n; w_in = w_ie at rest
    F[PHI, PHI] = -skew(w_ie)
    F[0, 4] = -1.0 / rm_h                       # d_w_en_E = -dv_N / M
    F[1, 3] = 1.0 / rn_h                        # d_w_en_N = dv_E / N
    F[2, 3] = tl / rn_h                         # d_w_en_U = dv_E tanL / N
    F[1, 6] = -w * sl                           # d_w_ie = W (0, -sinL, cosL) dlat
    F[2, 6] = w * cl
    # eq. (1): dv' = f_n x phi - 2 w_ie x dv + nabla_n + dg
    F[DV, PHI] = skew(np.array([0.0, 0.0, g]))
    F[DV, DV] = -2.0 * skew(w_ie)
    # normal gravity error: dg_U = -(dg/dh dh + dg/dL dlat) (gravity points down)
    dg_dh = float(earth.normal_gravity(lat_rad, height_m + 0.5)
                  - earth.normal_gravity(lat_rad, height_m - 0.5))
    dlat = 1e-4
    dg_dlat = float(earth.normal_gravity(lat_rad + dlat, height_m)
                    - earth.normal_gravity(lat_rad - dlat, height_m)) / (2 * dlat)
    F[5, 8] = -dg_dh
    F[5, 6] = -dg_dlat
    # position
    F[6, 4] = 1.0 / rm_h
    F[7, 3] = 1.0 / (rn_h * cl)
    F[8, 5] = 1.0
    G = np.zeros((9, 6))
    G[PHI, 0:3] = -np.eye(3)
    G[DV, 3:6] = np.eye(3)
    if vertical == VERTICAL_HOLD:
        F[list(HELD_STATES), :] = 0.0
        G[list(HELD_STATES), :] = 0.0
    return F, G


def active_states(vertical: str) -> NDArray:
    """Indices of the states that evolve (all nine, or seven with the height held)."""
    if vertical == VERTICAL_HOLD:
        return np.array([i for i in range(9) if i not in HELD_STATES])
    return np.arange(9)


def van_loan(F: NDArray, G: NDArray, h: float) -> tuple[NDArray, NDArray]:
    """Exact discretisation for an input constant over the step.

    Returns ``Phi = exp(F h)`` and ``Gamma = int_0^h exp(F s) ds G`` from the block
    exponential ``exp([[F, G], [0, 0]] h)`` (Van Loan 1978).
    """
    n, m = G.shape
    blk = np.zeros((n + m, n + m))
    blk[:n, :n] = F
    blk[:n, n:] = G
    e = scipy.linalg.expm(blk * h)
    return e[:n, :n], e[:n, n:]


def van_loan_noise(F: NDArray, Qc: NDArray, h: float) -> tuple[NDArray, NDArray]:
    """``Phi`` and the discrete covariance ``Qd = int_0^h e^{Fs} Qc e^{F's} ds`` of white
    noise with spectral density ``Qc`` (Van Loan 1978)."""
    n = F.shape[0]
    blk = np.zeros((2 * n, 2 * n))
    blk[:n, :n] = -F
    blk[:n, n:] = Qc
    blk[n:, n:] = F.T
    e = scipy.linalg.expm(blk * h)
    phi = e[n:, n:].T
    qd = phi @ e[:n, n:]
    return phi, 0.5 * (qd + qd.T)


# --------------------------------------------------------------------------- propagation
class ModalPropagator:
    """``x_{k+1} = Phi x_k + Gamma u_k`` run over whole chunks (vectorised).

    Parameters
    ----------
    F, G : ndarray
        Continuous model restricted to the active states (n, n) and (n, m).
    h : float
        Step [s].

    Notes
    -----
    ``Phi = V diag(lam) V^-1``; in modal coordinates ``z = V^-1 x`` each component
    obeys ``z_{k+1} = lam z_k + b_k`` with ``b = V^-1 Gamma u``, a first-order IIR
    filter (``lfilter``). The states are balanced (scaled to comparable magnitude)
    before the eigen-decomposition to keep ``V`` well conditioned. ``Phi`` of the
    moored INS has distinct eigenvalues (the Schuler pair split by Foucault, the
    Earth-rate pair, the longitude integrator at 1), so it is diagonalisable.
    """

    def __init__(self, F: NDArray, G: NDArray, h: float):
        self.h = float(h)
        self.phi, self.gamma = van_loan(F, G, self.h)
        # balance first (T^-1 Phi T with T diagonal, powers of 2: exact), so that the
        # eigenvectors of states of very different size (rad, m/s) stay well conditioned
        bal, (scale, _) = scipy.linalg.matrix_balance(self.phi, permute=False, separate=True)
        lam, Vb = np.linalg.eig(bal)
        cond = np.linalg.cond(Vb)
        if not np.isfinite(cond) or cond > 1e8:
            raise ValueError(f"state transition not safely diagonalisable (cond {cond:.3g})")
        self.lam = lam
        self.V = scale[:, None] * Vb
        self.Vinv = np.linalg.inv(Vb) / scale[None, :]
        self.cond = cond
        self._b = self.Vinv @ self.gamma           # (n, m) complex

    def run(self, u: NDArray, x0: NDArray) -> NDArray:
        """States after each of K steps.

        Parameters
        ----------
        u : (K, m, ...) ndarray
            Mean input over each step (trailing axes: independent columns).
        x0 : (n, ...) ndarray
            State at the start of the first step.

        Returns
        -------
        x : (K, n, ...) ndarray
            ``x[k]`` is the state at the end of step k.
        """
        u = np.asarray(u, dtype=float)
        K = u.shape[0]
        if K == 0:
            return np.zeros((0,) + np.shape(x0))
        cols = u.shape[2:]
        u2 = u.reshape(K, u.shape[1], -1)                  # (K, m, C)
        b = np.matmul(self._b, u2)                         # (K, n, C) complex
        z0 = self.Vinv @ np.asarray(x0, dtype=float).reshape(len(self.lam), -1)
        z = np.empty(b.shape, dtype=complex)
        for i, lam in enumerate(self.lam):
            zi = (lam * z0[i])[None, :]
            z[:, i], _ = scipy.signal.lfilter([1.0], [1.0, -lam], b[:, i], axis=0, zi=zi)
        x = np.matmul(self.V, z).real                      # (K, n, C)
        return x.reshape((K, len(self.lam)) + cols)


# --------------------------------------------------------------------------- the model
class LinearErrorModel:
    """Chunk-oriented linear error model of the moored INS on a fixed time grid.

    Parameters
    ----------
    site : Site
        Where the vehicle is moored.
    step_s : float
        Grid step [s] (the input is given as its exact integral over each step).
    vertical : {"hold", "free"}
        Vertical channel (see :func:`error_dynamics`).
    x0 : (9,) array_like, optional
        Initial error state (default zero).

    Examples
    --------
    >>> model = LinearErrorModel(Site(), step_s=1.0)
    >>> x = model.step(incr)        # incr: (K, 6) nav-frame increments, rad and m/s
    """

    def __init__(self, site: Site, step_s: float = 1.0, vertical: str = VERTICAL_HOLD,
                 x0: ArrayLike | None = None):
        self.site = site
        self.vertical = vertical
        self.step_s = float(step_s)
        self.F, self.G = error_dynamics(site.lat_rad, site.height_m, vertical)
        self.active = active_states(vertical)
        self._Fa = self.F[np.ix_(self.active, self.active)]
        self._Ga = self.G[self.active]
        self._props: dict[float, ModalPropagator] = {}
        self.x = np.zeros(9) if x0 is None else np.array(x0, dtype=float)
        if vertical == VERTICAL_HOLD:
            self.x[list(HELD_STATES)] = 0.0
        self.steps = 0

    def propagator(self, h: float) -> ModalPropagator:
        """The (cached) discretisation for a step of ``h`` seconds."""
        key = round(float(h), 12)
        p = self._props.get(key)
        if p is None:
            p = ModalPropagator(self._Fa, self._Ga, key)
            self._props[key] = p
        return p

    def step(self, incr: ArrayLike, h: float | None = None) -> NDArray:
        """Advance over K grid steps and return the states at their ends.

        Parameters
        ----------
        incr : (K, 6) array_like
            Exact integral over each step of ``(eps_n, nabla_n)``: gyro error angle [rad]
            and accelerometer error velocity [m/s] in ENU.
        h : float, optional
            Step length [s] (default ``step_s``; a shorter one for a final partial step).

        Returns
        -------
        x : (K, 9) ndarray
        """
        h = self.step_s if h is None else float(h)
        incr = np.asarray(incr, dtype=float)
        xa = self.propagator(h).run(incr / h, self.x[self.active])
        out = np.zeros((len(incr), 9))
        out[:, self.active] = xa
        if len(incr):
            self.x = out[-1].copy()
            self.steps += len(incr)
        return out


def position_errors_m(site: Site, states: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """Latitude (north), longitude (east) and height error in metres, the contract's
    convention ``dlat (M + h)``, ``dlon (N + h) cos(lat)``; ``states`` (..., 9)."""
    rm_h, rn_h = earth.principal_radii(site.lat_rad, site.height_m)
    s = np.asarray(states)
    return (s[..., I_DLAT] * rm_h, s[..., I_DLON] * rn_h * math.cos(site.lat_rad),
            s[..., I_DH])


def enu_from_position_states(site: Site) -> NDArray:
    """(3, 9) matrix mapping the state to the ENU position error [m] (E, N, U)."""
    rm_h, rn_h = (float(r) for r in earth.principal_radii(site.lat_rad, site.height_m))
    T = np.zeros((3, 9))
    T[0, I_DLON] = rn_h * math.cos(site.lat_rad)
    T[1, I_DLAT] = rm_h
    T[2, I_DH] = 1.0
    return T


# --------------------------------------------------------------------------- inputs
def grid_sum(values: NDArray, per_step: int) -> NDArray:
    """Sum consecutive groups of ``per_step`` rows (the last group may be shorter)."""
    n = len(values)
    if n == 0:
        return np.zeros((0,) + values.shape[1:])
    starts = np.arange(0, n, per_step)
    return np.add.reduceat(values, starts, axis=0)


def rotate_to_nav(rot_n_imu: NDArray, v_b: NDArray) -> NDArray:
    """Rotate IMU-frame vectors into ENU with the quaternions ``rot_n_imu`` (N, 4)."""
    return quat_rotate(rot_n_imu, v_b)


# --------------------------------------------------------------------------- scenario inputs
def deterministic_config(imu: ImuConfig) -> ImuConfig:
    """The IMU configuration with its random constants drawn (as the simulation draws
    them from ``imu.seed``) and every noise term off: ARW, VRW, bias instability, rate
    random walk and output quantization. What remains is the deterministic part of
    every error term (bias, scale factor and asymmetry, quadratic, misalignment,
    dynamic misalignment, g-sensitivity, temperature terms)."""
    from dataclasses import replace

    from rins_imu_sim.model import resolve_constants

    eff = resolve_constants(imu)
    g = replace(eff.gyro, arw_deg_rth=0.0, bias_instability_deg_h=0.0, rrw_deg_h_rth=0.0,
                pulse_weight_arcsec=0.0)
    a = replace(eff.accel, vrw_ug_rthz=0.0, bias_instability_ug=0.0, pulse_weight_mm_s=0.0)
    return replace(eff, gyro=g, accel=a)


def _time_invariant(imu: ImuConfig) -> bool:
    """True when no error term depends on time except through the motion: no noise
    and no temperature coefficient acting on a varying temperature."""
    g, a = imu.gyro, imu.accel
    if (g.arw_deg_rth or g.bias_instability_deg_h or g.rrw_deg_h_rth or g.pulse_weight_arcsec
            or a.vrw_ug_rthz or a.bias_instability_ug or a.pulse_weight_mm_s):
        return False
    t = imu.temperature
    varies = t.warmup_rise_degc != 0.0 or t.daily_amplitude_degc != 0.0
    coeffs = (imu.gyro.bias_tc_deg_h_per_degc, imu.gyro.scale_factor_tc_ppm_per_degc,
              imu.accel.bias_tc_ug_per_degc, imu.accel.scale_factor_tc_ppm_per_degc)
    return not (varies and any(any(c) for c in coeffs))


class TruthSamples:
    """Exact truth increments and mid-sample attitudes of a block of IMU samples,
    the last block kept so that several error models (the covariance tracker's unit
    constants) measuring the same samples share one truth computation."""

    def __init__(self, schedule, site: Site, rate_hz: float):
        from rins_kinematics.truth import Truth

        self.schedule = schedule
        self.site = site
        self.rate_hz = float(rate_hz)
        self._truth = Truth(schedule, site)
        self._last: tuple | None = None

    def get(self, k0: int, k1: int) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """``(t_ns (N+1,), dtheta_b (N, 3), dv_b (N, 3), rot_n_imu at the middles (N, 4))``
        of samples ``k0+1 .. k1``."""
        if self._last is not None and self._last[0] == (k0, k1):
            return self._last[1]
        from rins_common.rotation import quat_mul
        from rins_common.timing import sample_times_ns

        t = sample_times_ns(self.rate_hz, k0, k1 + 1)
        dth, dv = self._truth.increments(t)
        tm = t[:-1] + (t[1:] - t[:-1]) // 2
        q_vi = self.schedule.rot_vehicle_imu(tm)
        q = quat_mul(np.broadcast_to(self.site.rot_n_vehicle, q_vi.shape), q_vi)
        self._last = ((k0, k1), (t, dth, dv, q))
        return t, dth, dv, q


class NavErrorInputs:
    """Per-grid-step ENU error increments of an IMU error model (the model's input).

    For each IMU sample the error increment is ``measured - true`` of the IMU
    engineer's :class:`rins_imu_sim.model.ImuModel` (noise off, see
    :func:`deterministic_config`) applied to the exact truth increments of
    :class:`rins_kinematics.truth.Truth`, rotated into ENU with ``rot_n_imu`` of the
    schedule at the sample's middle; a grid step sums ``samples_per_step`` samples.

    When nothing varies but the motion and the schedule's cycle is a whole number of
    grid steps (and of samples), the inputs are periodic: one cycle is computed and
    reused (exact, since the same stamps, truth and errors repeat).

    Parameters
    ----------
    schedule, site : Schedule, Site
    imu : ImuConfig
        Configuration used as is (pass :func:`deterministic_config` for the error run).
    samples_per_step : int
    """

    #: Grid steps generated per block on the sequential path (bounds memory).
    BLOCK_STEPS = 1800

    def __init__(self, schedule, site: Site, imu, samples_per_step: int,
                 truth: TruthSamples | None = None):
        self.schedule = schedule
        self.site = site
        self.imu = imu
        self.rate_hz = float(imu.rate_hz)
        self.m = int(samples_per_step)
        self._truth = truth if truth is not None else TruthSamples(schedule, site, self.rate_hz)
        self._period_steps = self._find_period() if _time_invariant(imu) else None
        self._cache: NDArray | None = None
        self._model = None
        self._next_step = 0

    def _find_period(self) -> int | None:
        from rins_common.timing import sample_times_ns

        rate = self.rate_hz
        if self.schedule.cycle_ns == 0:
            period_samples = self.m
        else:
            ps = self.schedule.cycle_ns * rate / NS
            if abs(ps - round(ps)) > 1e-9:
                return None
            period_samples = int(round(ps))
            if period_samples % self.m:
                return None
        t = sample_times_ns(rate, 0, 2 * period_samples + 1)
        shift = t[period_samples]
        if self.schedule.cycle_ns and shift != self.schedule.cycle_ns:
            return None
        if not np.array_equal(t[period_samples:] - t[:period_samples + 1],
                              np.full(period_samples + 1, shift)):
            return None
        return period_samples // self.m

    def _samples(self, model, k0: int, k1: int) -> NDArray:
        """ENU error increments (N, 6) of samples k0+1..k1 (rad, m/s)."""
        t, dth, dv, q = self._truth.get(k0, k1)
        dth_m, dv_m, _ = model.measure(t, dth, dv)
        out = np.empty((len(dth), 6))
        out[:, :3] = rotate_to_nav(q, dth_m - dth)
        out[:, 3:] = rotate_to_nav(q, dv_m - dv)
        return out

    def _new_model(self):
        from rins_imu_sim.model import ImuModel
        return ImuModel(self.imu)

    def steps(self, j0: int, j1: int) -> NDArray:
        """Summed increments of grid steps ``j0 .. j1 - 1``, shape (K, 6)."""
        if self._period_steps is not None:
            if self._cache is None:
                P = self._period_steps
                self._cache = grid_sum(self._samples(self._new_model(), 0, P * self.m), self.m)
            idx = np.arange(j0, j1) % self._period_steps
            return self._cache[idx]
        if self._model is None or j0 != self._next_step:
            if j0 < self._next_step or self._model is None:
                self._model, self._next_step = self._new_model(), 0
            if j0 > self._next_step:        # skip ahead (the model is sequential)
                self.steps(self._next_step, j0)
        out = []
        j = j0
        while j < j1:
            jb = min(j1, j + self.BLOCK_STEPS)
            out.append(grid_sum(self._samples(self._model, j * self.m, jb * self.m), self.m))
            j = jb
        self._next_step = j1
        return np.concatenate(out) if out else np.zeros((0, 6))

    def partial(self, j: int, r: int) -> NDArray:
        """Increments of the first ``r`` samples of step ``j`` (a final partial step),
        shape (1, 6), computed with a fresh model (deterministic, time-invariant case)
        or by continuing the sequential one."""
        if self._period_steps is not None:
            P = self._period_steps
            jj = j % P
            s = self._samples(self._new_model(), 0, jj * self.m + r)
            return s[jj * self.m:].sum(axis=0, keepdims=True)
        if self._model is None or self._next_step != j:
            self.steps(0, 0)
            self._model, self._next_step = self._new_model(), 0
            self.steps(0, j)
        s = self._samples(self._model, j * self.m, j * self.m + r)
        self._model = None          # the sequential model moved past a step boundary
        return s.sum(axis=0, keepdims=True)


def samples_per_step(rate_hz: float, step_s: float) -> int:
    """Whole IMU samples in one grid step (at least one)."""
    return max(1, int(round(float(step_s) * float(rate_hz))))


def initial_state(site: Site, ins) -> NDArray:
    """Initial error state (9,) from the ``ins.initial_*`` keys.

    The strapdown sets ``q_est = exp(psi) q_true`` (rins_ins.strapdown.initial_state),
    i.e. ``C_hat = (I + [psi x]) C``, so ``phi = -psi`` in this model's convention.
    """
    x0 = np.zeros(9)
    x0[PHI] = -np.asarray(ins.initial_attitude_error_arcsec, dtype=float) * ARCSEC
    x0[DV] = np.asarray(ins.initial_velocity_error_m_s, dtype=float)
    de, dn, du = (float(v) for v in ins.initial_position_error_m)
    rm_h, rn_h = (float(r) for r in earth.principal_radii(site.lat_rad, site.height_m))
    x0[I_DLAT] = dn / rm_h
    x0[I_DLON] = de / (rn_h * math.cos(site.lat_rad))
    x0[I_DH] = du
    if ins.vertical == VERTICAL_HOLD:
        x0[list(HELD_STATES)] = 0.0
    return x0


@dataclass(frozen=True)
class LinearModelResult:
    """The linear model's error history on its grid (errors are INS - truth).

    Attributes
    ----------
    t_ns : (K+1,) int64
        Grid times, from 0 [ns].
    states : (K+1, 9)
        Error state at those times (:data:`STATE_NAMES`).
    north_m, east_m, up_m : (K+1,)
        Latitude, longitude and height errors [m] (contract convention).
    lat_error_arcsec, lon_error_arcsec : (K+1,)
    radial_m : (K+1,)
        Horizontal radial error [m].
    """

    t_ns: NDArray
    states: NDArray
    north_m: NDArray
    east_m: NDArray
    up_m: NDArray
    lat_error_arcsec: NDArray
    lon_error_arcsec: NDArray
    wall_s: float = 0.0

    @property
    def t_s(self) -> NDArray:
        return self.t_ns / NS

    @property
    def radial_m(self) -> NDArray:
        return np.hypot(self.north_m, self.east_m)

    @property
    def radial_nmi(self) -> NDArray:
        return self.radial_m / NMI


def run_linear_model(scenario, duration_s: float | None = None, step_s: float = 1.0,
                     chunk_steps: int = 21600) -> LinearModelResult:
    """The linear error model over a whole scenario (every deterministic IMU error term).

    Parameters
    ----------
    scenario : rins_tools.scenario.Scenario
        Validated scenario (site, turntable, imu, ins sections are used).
    duration_s : float, optional
        Default: the scenario's ``duration_s``.
    step_s : float
        Grid step [s]; rounded to whole IMU samples.
    chunk_steps : int
        Grid steps per vectorised chunk (bounds memory; the result does not depend on it).
    """
    import time

    t_start = time.perf_counter()
    from rins_common.timing import stamps_of

    site, ins, imu = scenario.site, scenario.ins, scenario.imu
    dur = float(scenario.duration_s if duration_s is None else duration_s)
    rate = float(imu.rate_hz)
    m = samples_per_step(rate, step_s)
    n_samples = int(round(dur * rate))
    n_full, rem = divmod(n_samples, m)
    inputs = NavErrorInputs(scenario.turntable.schedule(), site, deterministic_config(imu), m)
    model = LinearErrorModel(site, m / rate, ins.vertical, initial_state(site, ins))
    states = [model.x[None, :].copy()]
    for j0 in range(0, n_full, chunk_steps):
        j1 = min(n_full, j0 + chunk_steps)
        states.append(model.step(inputs.steps(j0, j1)))
    knots = np.arange(0, n_full + 1, dtype=np.int64) * m
    if rem:
        states.append(model.step(inputs.partial(n_full, rem), h=rem / rate))
        knots = np.append(knots, n_samples)
    x = np.concatenate(states)
    t_ns = stamps_of(rate, knots)       # grid times = stamps of every m-th sample
    north, east, up = position_errors_m(site, x)
    return LinearModelResult(t_ns=t_ns, states=x, north_m=north, east_m=east, up_m=up,
                             lat_error_arcsec=x[:, I_DLAT] / ARCSEC,
                             lon_error_arcsec=x[:, I_DLON] / ARCSEC,
                             wall_s=time.perf_counter() - t_start)


# --------------------------------------------------------------------------- covariance
def _unit_configs(imu) -> list[tuple[str, float, object]]:
    """``(label, sigma [key unit], unit config)`` for each random constant with a sigma.

    The unit config has that one term at 1 (in its key's unit) and every other term
    zero, so the linear model driven by it is the sensitivity of the position error
    to the constant (the error model is linear in each of these constants).
    """
    from dataclasses import replace

    from rins_common.config import MISALIGNMENT_KEYS
    from rins_imu_sim.config import AccelConfig, GyroConfig, ImuConfig
    from rins_imu_sim.model import CONSTANT_TERMS

    zero = {"gyro": GyroConfig(), "accel": AccelConfig()}
    out = []
    for sec, key, sigma_key, n in CONSTANT_TERMS:
        sigma = float(getattr(getattr(imu, sec), sigma_key))
        if sigma == 0.0:
            continue
        for i in range(n):
            if n == 3:
                value: object = tuple(1.0 if j == i else 0.0 for j in range(3))
                label = f"imu.{sec}.{key}[{'xyz'[i]}]"
            else:
                value = {k: (1.0 if j == i else 0.0) for j, k in enumerate(MISALIGNMENT_KEYS)}
                label = f"imu.{sec}.{key}.{MISALIGNMENT_KEYS[i]}"
            part = replace(zero[sec], **{key: value})
            cfg = ImuConfig(rate_hz=imu.rate_hz, seed=imu.seed, **{sec: part})
            out.append((label, sigma, cfg))
    return out


class CovarianceTracker:
    """Online covariance of the INS error from the scenario's 1-sigma values.

    What it propagates (all through the same linear model as :class:`LinearErrorModel`):

    * random constants (``imu.{gyro,accel}.{bias,scale_factor,misalignment}_sigma_*``):
      exactly, as ``x = S c`` with the sensitivity ``S`` of the state to each constant
      driven by the IMU error model with that constant at one unit, rotated by the
      schedule (:class:`NavErrorInputs`), and ``cov(c) = diag(sigma^2)``;
    * white noise (``imu.gyro.arw_deg_rth``, ``imu.accel.vrw_ug_rthz``): exactly;
      isotropic white noise stays isotropic when rotated into ENU, so its ENU spectral
      density is ``ARW^2 I`` / ``VRW^2 I`` whatever the gimbal does, discretised by
      Van Loan's method;
    * bias instability (first-order Gauss-Markov) and rate random walk: as ENU-frame
      processes with the same statistics, i.e. the modulation by the rotation is
      ignored. That is exact with the gimbal held (``turntable.sequence: none``) and
      an approximation otherwise (the rotation averages part of these errors out, so
      the covariance is then on the high side);
    * output quantization: not modelled (the remainder is carried, so the angle and
      velocity errors it causes stay bounded by half a pulse).

    :attr:`covariance_type` is ``COVARIANCE_TYPE_DIAGONAL_KNOWN`` (2) when everything
    in the scenario is propagated exactly, ``COVARIANCE_TYPE_APPROXIMATED`` (1)
    otherwise (the full 3x3 matrix is filled in both cases); :attr:`approximations`
    says why.

    Parameters
    ----------
    schedule : Schedule
    site : Site
    imu : ImuConfig
        The scenario's IMU section (sigma keys, noise keys, rate).
    vertical : {"hold", "free"}
        As ``ins.vertical``.
    step_s : float
        Grid step [s], rounded to whole IMU samples.

    Examples
    --------
    >>> tracker = CovarianceTracker.from_scenario(scenario)
    >>> cov_enu = tracker.position_covariance_enu(t_ns)   # (3, 3) m^2, E N U
    """

    def __init__(self, schedule, site: Site, imu, vertical: str = VERTICAL_HOLD,
                 step_s: float = 1.0):
        self.site = site
        self.rate_hz = float(imu.rate_hz)
        self.m = samples_per_step(self.rate_hz, step_s)
        self.h = self.m / self.rate_hz
        self._model = LinearErrorModel(site, self.h, vertical)
        self.active = self._model.active
        na = len(self.active)
        self._T = enu_from_position_states(site)
        # random constants
        cols = _unit_configs(imu)
        self.constants = [c[0] for c in cols]
        self._sigma2 = np.array([c[1] for c in cols]) ** 2
        shared = TruthSamples(schedule, site, self.rate_hz)
        self._inputs = [NavErrorInputs(schedule, site, c[2], self.m, shared) for c in cols]
        self._S = np.zeros((na, len(cols)))
        # noise processes: augmented, time-invariant
        g, a = imu.gyro, imu.accel
        from rins_common.units import DEG_H, DEG_H_RTH, DEG_RTH, UG, UG_RTHZ
        Fa, Ga = self._model._Fa, self._model._Ga
        blocks = []            # (input columns of Ga, F diagonal, PSD, initial variance)
        self.approximations: list[str] = []
        rotating = schedule.cycle_ns != 0
        if g.bias_instability_deg_h > 0:
            s, tau = g.bias_instability_deg_h * DEG_H, g.bias_instability_tau_s
            blocks.append((slice(0, 3), -1.0 / tau, 2 * s * s / tau, s * s))
            if rotating:
                self.approximations.append("gyro bias instability treated as an ENU-frame "
                                           "Gauss-Markov process (rotation ignored)")
        if g.rrw_deg_h_rth > 0:
            blocks.append((slice(0, 3), 0.0, (g.rrw_deg_h_rth * DEG_H_RTH) ** 2, 0.0))
            if rotating:
                self.approximations.append("gyro rate random walk treated as an ENU-frame "
                                           "random walk (rotation ignored)")
        if a.bias_instability_ug > 0:
            s, tau = a.bias_instability_ug * UG, a.bias_instability_tau_s
            blocks.append((slice(3, 6), -1.0 / tau, 2 * s * s / tau, s * s))
            if rotating:
                self.approximations.append("accelerometer bias instability treated as an "
                                           "ENU-frame Gauss-Markov process (rotation ignored)")
        if g.pulse_weight_arcsec > 0 or a.pulse_weight_mm_s > 0:
            self.approximations.append("output quantization not modelled (bounded error)")
        n = na + 3 * len(blocks)
        F = np.zeros((n, n))
        F[:na, :na] = Fa
        Qc = np.zeros((n, n))
        arw, vrw = g.arw_deg_rth * DEG_RTH, a.vrw_ug_rthz * UG_RTHZ
        Qw = np.diag([arw ** 2] * 3 + [vrw ** 2] * 3)
        Qc[:na, :na] = Ga @ Qw @ Ga.T
        P0 = np.zeros((n, n))
        for i, (cols_in, f, psd, var0) in enumerate(blocks):
            r = slice(na + 3 * i, na + 3 * i + 3)
            F[:na, r] = Ga[:, cols_in]
            F[r, r] = f * np.eye(3)
            Qc[r, r] = psd * np.eye(3)
            P0[r, r] = var0 * np.eye(3)
        self._Fn, self._Qcn = F, Qc
        self._noise = bool(np.any(Qc) or np.any(P0))
        self._phi_n, self._qd_n = van_loan_noise(F, Qc, self.h)
        self._P = P0
        self._j = 0
        self._partial: dict[int, tuple] = {}

    @classmethod
    def from_scenario(cls, scenario, step_s: float = 1.0) -> CovarianceTracker:
        """Tracker for a validated :class:`rins_tools.scenario.Scenario`."""
        return cls(scenario.turntable.schedule(), scenario.site, scenario.imu,
                   scenario.ins.vertical, step_s)

    @classmethod
    def from_sections(cls, site: dict | None, turntable: dict | None, imu: dict | None,
                      vertical: str = VERTICAL_HOLD, step_s: float = 1.0
                      ) -> CovarianceTracker:
        """Tracker from the ``site``, ``turntable`` and ``imu`` mappings of a scenario
        (e.g. the YAML latched on ``/rins/scenario``), validated by their packages.

        Use the scenario's ``imu`` section, with its sigmas: the effective values
        published on ``/rins/imu/error_model`` have the random constants drawn (their
        sigmas 0), which an INS does not know.
        """
        from rins_imu_sim.config import ImuConfig
        from rins_turntable.config import TurntableConfig

        tt = TurntableConfig.from_dict(turntable)
        return cls(tt.schedule(), Site.from_dict(site), ImuConfig.from_dict(imu), vertical,
                   step_s)

    # -- what is known ------------------------------------------------------------------
    @property
    def enabled(self) -> bool:
        """True when the scenario has any stochastic term (else the covariance is 0)."""
        return bool(self.constants) or self._noise

    @property
    def exact(self) -> bool:
        return not self.approximations

    @property
    def covariance_type(self) -> int:
        """NavSatFix ``position_covariance_type``: DIAGONAL_KNOWN (2) when every
        stochastic term is propagated exactly, APPROXIMATED (1) otherwise, UNKNOWN (0)
        when the scenario has none."""
        if not self.enabled:
            return COVARIANCE_TYPE_UNKNOWN
        return COVARIANCE_TYPE_DIAGONAL_KNOWN if self.exact else COVARIANCE_TYPE_APPROXIMATED

    # -- propagation ----------------------------------------------------------------------
    def _step_inputs(self, j0: int, j1: int) -> NDArray:
        if not self._inputs:
            return np.zeros((j1 - j0, 6, 0))
        return np.stack([src.steps(j0, j1) for src in self._inputs], axis=-1)

    def _advance(self, j1: int, want: NDArray | None = None) -> list:
        """Advance the committed state to grid step ``j1``; return the covariances
        ``(S, P)`` at the steps listed in ``want`` (sorted, within (j, j1])."""
        got = []
        prop = self._model.propagator(self.h)
        chunk = 3600
        want = np.zeros(0, dtype=np.int64) if want is None else np.asarray(want)
        while self._j < j1:
            j0, jb = self._j, min(j1, self._j + chunk)
            sel = want[(want > j0) & (want <= jb)] - j0 - 1     # indices within the chunk
            if self._inputs:
                S_hist = prop.run(self._step_inputs(j0, jb) / self.h, self._S)
            P_hist = {}
            if self._noise:
                need = set(sel.tolist())
                for k in range(jb - j0):
                    self._P = self._phi_n @ self._P @ self._phi_n.T + self._qd_n
                    if k in need:
                        P_hist[k] = self._P
            for k in sel:
                got.append((S_hist[k] if self._inputs else self._S,
                            P_hist.get(k, self._P)))
            if self._inputs:
                self._S = S_hist[-1]
            self._j = jb
        return got

    def _partial_step(self, r: int) -> tuple[NDArray, NDArray]:
        """``(S, P)`` ``r`` samples past the committed grid step (not committed)."""
        if r not in self._partial:
            hr = r / self.rate_hz
            prop = ModalPropagator(self._model._Fa, self._model._Ga, hr)
            phi_n, qd_n = van_loan_noise(self._Fn, self._Qcn, hr)
            self._partial[r] = (prop, phi_n, qd_n, hr)
        prop, phi_n, qd_n, hr = self._partial[r]
        S = self._S
        if self._inputs:
            u = np.stack([src.partial(self._j, r) for src in self._inputs], axis=-1)
            S = prop.run(u / hr, self._S)[0]
        P = phi_n @ self._P @ phi_n.T + qd_n if self._noise else self._P
        return S, P

    def _compose(self, S: NDArray, P: NDArray) -> NDArray:
        """Active-state covariance(s) ``S diag(sigma^2) S' + P``; (..., na, na)."""
        na = len(self.active)
        St = np.swapaxes(S, -1, -2)
        return np.matmul(S * self._sigma2, St) + P[..., :na, :na]

    def _full(self, cov_a: NDArray) -> NDArray:
        out = np.zeros(cov_a.shape[:-2] + (9, 9))
        idx = self.active
        out[..., idx[:, None], idx[None, :]] = cov_a
        return out

    def _enu(self, cov_a: NDArray) -> NDArray:
        Ta = self._T[:, self.active]
        return np.matmul(np.matmul(Ta, cov_a), Ta.T)

    def _locate(self, t_ns: ArrayLike) -> tuple[NDArray, NDArray]:
        """Grid step and remainder (samples) of the last IMU stamp ``<= t_ns``."""
        from rins_common.timing import sample_counts
        k = np.maximum(sample_counts(self.rate_hz, np.atleast_1d(t_ns)), 0)
        return np.divmod(k, self.m)

    def _at(self, t_ns: int) -> NDArray:
        (j,), (r,) = self._locate(int(t_ns))
        if j < self._j:
            raise ValueError(f"time {t_ns} ns is before the tracker's state "
                             f"(step {self._j}); calls must not go back in time")
        self._advance(int(j))
        S, P = (self._S, self._P) if r == 0 else self._partial_step(int(r))
        return self._compose(S, P)

    def state_covariance(self, t_ns: int) -> NDArray:
        """Covariance (9, 9) of the error state at ``t_ns`` (non-decreasing calls).

        Evaluated at the last IMU sample stamp ``<= t_ns``.
        """
        return self._full(self._at(t_ns))

    def position_covariance_enu(self, t_ns: int) -> NDArray:
        """ENU position covariance (3, 3) [m^2] at ``t_ns`` (E, N, U; the
        ``NavSatFix.position_covariance`` order, row-major)."""
        return self._enu(self._at(t_ns))

    def __call__(self, t_ns: int) -> tuple[NDArray, int] | None:
        """The INS node's covariance source: ``(cov_enu_m2 (3, 3), covariance_type)``
        at ``t_ns``, or None when the scenario has no stochastic term."""
        if not self.enabled:
            return None
        return self.position_covariance_enu(t_ns), self.covariance_type

    def position_covariances_enu(self, t_ns: ArrayLike) -> NDArray:
        """Bulk form of :meth:`position_covariance_enu` for increasing ``t_ns`` (N, 3, 3)."""
        t = np.atleast_1d(np.asarray(t_ns, dtype=np.int64))
        out = np.empty((len(t), 3, 3))
        js, rs = self._locate(t)
        i = 0
        while i < len(t):
            if rs[i] == 0 and js[i] > self._j:
                # every on-grid time up to the next off-grid one, in one pass
                k = i
                while k < len(t) and rs[k] == 0:
                    k += 1
                want = js[i:k]
                got = self._advance(int(want[-1]), want)
                S = np.array([g[0] for g in got])
                P = np.array([g[1] for g in got])
                out[i:k] = self._enu(self._compose(S, P))
                i = k
            else:
                out[i] = self.position_covariance_enu(int(t[i]))
                i += 1
        return out


__all__ = [
    "STATE_NAMES", "VERTICAL_HOLD", "VERTICAL_FREE", "error_dynamics", "active_states",
    "van_loan", "van_loan_noise", "ModalPropagator", "LinearErrorModel",
    "position_errors_m", "enu_from_position_states", "grid_sum", "rotate_to_nav",
    "deterministic_config", "TruthSamples", "NavErrorInputs", "samples_per_step", "initial_state",
    "LinearModelResult", "run_linear_model", "CovarianceTracker",
    "COVARIANCE_TYPE_UNKNOWN", "COVARIANCE_TYPE_APPROXIMATED",
    "COVARIANCE_TYPE_DIAGONAL_KNOWN", "COVARIANCE_TYPE_KNOWN",
]
