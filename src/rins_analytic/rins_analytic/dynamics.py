"""Linear error dynamics of the moored INS and their exact discretisation (ROS-free).

The paper's eqs. (1)-(2) (Kim et al. 2018; Titterton & Weston ch. 12, "phi-angle"
form: errors expressed in the true ENU navigation frame), linearised about the
moored vehicle: velocity zero, specific force ``f_n = (0, 0, g)``, WGS-84 radii and
normal gravity from :mod:`rins_common.earth`. The same equations about a moving truth
(velocity, time-varying specific force, latitude along the track) are
:func:`moving_error_dynamics`, discretised per grid step by :mod:`rins_analytic.moving`.

State (errors are INS - truth)
------------------------------
``x = (phi_E, phi_N, phi_U, dv_E, dv_N, dv_U, dlat, dlon, dh)`` in rad, m/s, rad,
rad, m, with the attitude error defined by ``C_hat = (I - [phi x]) C`` (``C`` the true
``rot_n_imu``), so a small rotation ``phi`` of the computed navigation frame about
the true one.

Equations (``W`` = Earth rate, ``L`` latitude, ``M``/``N`` meridian/transverse radius
plus height, ``g`` normal gravity; ``eps_n = C delta_omega_b`` and
``nabla_n = C delta_f_b`` are the sensor errors, measured - true, rotated into ENU
with the *same* schedule the IMU uses, :mod:`rins_analytic.inputs`)::

    phi'  = -w_ie x phi + d_w_in - eps_n                               (2)
        d_w_in = (-dv_N / M,  dv_E / N - W sinL dlat,  dv_E tanL / N + W cosL dlat)
    dv'   = f_n x phi - 2 w_ie x dv + nabla_n + dg                      (1)
        f_n x phi = (-g phi_N, g phi_E, 0),  dg = (0, 0, 2 g dh / R - dg/dL dlat)
    dlat' = dv_N / M,   dlon' = dv_E / (N cosL),   dh' = dv_U

(the terms of eq. (1)-(2) multiplied by the true velocity vanish at rest). With the
vertical channel held (``ins.vertical: hold``, the default) ``dv_U = dh = 0`` and the
model has seven states.

Moving vehicle
--------------
About a moving truth (velocity ``v = vel_n``, specific force ``f_n``, ``w_in = w_ie +
w_en``), :func:`moving_error_dynamics`::

    phi'  = -w_in x phi + d_w_in - eps_n
        d_w_in = d_w_ie + d_w_en,  d_w_ie = W (0, -sinL, cosL) dlat
        d_w_en = (-dv_N / M + v_N dh / M^2,  dv_E / N - v_E dh / N^2,
                  dv_E tanL / N + v_E dlat / (N cos^2 L) - v_E tanL dh / N^2)
    dv'   = f_n x phi - (2 w_ie + w_en) x dv + v x (2 d_w_ie + d_w_en) + nabla_n + dg
    dlat' = dv_N / M - v_N dh / M^2
    dlon' = dv_E / (N cosL) + v_E tanL dlat / (N cosL) - v_E dh / (N^2 cosL)
    dh'   = dv_U

(the radii's own latitude derivatives, relative ``e^2 ~ 7e-3`` of terms already ``v / R``
small, are neglected).

Discretisation
--------------
The input enters as the exact interval integral over each grid step of ``h`` seconds
(default 1 s). Over one step the state moves exactly as ``x_{k+1} = Phi x_k + Gamma u_k``
with ``Phi = exp(F h)`` and ``Gamma = int_0^h exp(F s) ds G`` (Van Loan's block
exponential), where ``u_k`` is the step's mean input. The only approximation is that the
input's shape *within* a step is replaced by its mean: the error is the first moment of
the deviation, of relative size ``||F|| h * (rate of change of the input) h / 12``.
``||F||`` is the Schuler frequency ``w_s = 1.24e-3 rad/s`` (the Earth-rate and Foucault
terms are 17 and 29 times slower), so with h = 1 s and inputs switching only at whole
seconds (yuan16) or rotating at 12 deg/s (0.21 rad/s) inside turns the error is
``< 1.24e-3 * 0.21 / 12 = 2e-5`` of a step's contribution and does not accumulate
secularly: far below the 0.1 % the model is held to. Stops (constant input) are exact.

Propagation is vectorised by diagonalising ``Phi = V diag(lambda) V^-1``: each mode
is a first-order recursion ``z_{k+1} = lambda z_k + (V^-1 Gamma u)_k`` run by
:func:`scipy.signal.lfilter` over a whole chunk, the state carried between chunks.
"""
from __future__ import annotations

import math

import numpy as np
import scipy.linalg
import scipy.signal
from numpy.typing import ArrayLike, NDArray

from rins_common import earth
from rins_common.conventions import VERTICAL_FREE, VERTICAL_HOLD, VERTICAL_MODES
from rins_common.rotation import skew
from rins_common.site import Site

#: State names, in order.
STATE_NAMES: tuple[str, ...] = ("phi_e", "phi_n", "phi_u", "dv_e", "dv_n", "dv_u", "dlat",
                                "dlon", "dh")
PHI = slice(0, 3)
DV = slice(3, 6)
I_DLAT, I_DLON, I_DH, I_DVU = 6, 7, 8, 5
#: States that stay zero with the vertical channel held.
HELD_STATES: tuple[int, ...] = (I_DVU, I_DH)


# --------------------------------------------------------------------------- dynamics
def _gravity_gradients(lat_rad: float, height_m: float) -> tuple[float, float]:
    """``(dg/dh [1/s^2], dg/dL [m/s^2/rad])`` of normal gravity, by central differences."""
    dg_dh = float(earth.normal_gravity(lat_rad, height_m + 0.5)
                  - earth.normal_gravity(lat_rad, height_m - 0.5))
    dlat = 1e-4
    dg_dlat = float(earth.normal_gravity(lat_rad + dlat, height_m)
                    - earth.normal_gravity(lat_rad - dlat, height_m)) / (2 * dlat)
    return dg_dh, dg_dlat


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
    if vertical not in VERTICAL_MODES:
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
    dg_dh, dg_dlat = _gravity_gradients(lat_rad, height_m)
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


def moving_error_dynamics(lat_rad: ArrayLike, height_m: ArrayLike, vel_n: ArrayLike,
                          f_n: ArrayLike, vertical: str = VERTICAL_HOLD) -> NDArray:
    """State matrices ``F`` (K, 9, 9) of the INS on a moving vehicle at K instants.

    The equations of the module doc's "Moving vehicle", linearised about the moving
    truth. At rest with ``f_n = (0, 0, g)`` this is :func:`error_dynamics` bit for bit (a
    test). The input matrix ``G`` is :func:`error_dynamics`' (constant).

    Parameters
    ----------
    lat_rad, height_m : (K,) array_like
        True geodetic latitude [rad] and height [m].
    vel_n : (K, 3) array_like
        True velocity over the Earth, ENU [m/s].
    f_n : (K, 3) array_like
        True specific force, ENU [m/s^2].
    vertical : {"hold", "free"}
        ``hold``: the rows of ``dv_U`` and ``dh`` are zero (their columns are kept: on a
        moving vehicle the held channel's own error, ``-v_U`` and ``h_ref - h``, drives
        the others through them).

    Returns
    -------
    F : (K, 9, 9) ndarray
    """
    if vertical not in VERTICAL_MODES:
        raise ValueError(f"vertical must be {VERTICAL_HOLD!r} or {VERTICAL_FREE!r}, "
                         f"got {vertical!r}")
    lat = np.atleast_1d(np.asarray(lat_rad, dtype=float))
    h = np.broadcast_to(np.asarray(height_m, dtype=float), lat.shape)
    v = np.broadcast_to(np.asarray(vel_n, dtype=float), lat.shape + (3,))
    f = np.broadcast_to(np.asarray(f_n, dtype=float), lat.shape + (3,))
    cl, tl = np.cos(lat), np.tan(lat)
    rm_h, rn_h = earth.principal_radii(lat, h)
    w_ie = earth.earth_rate_n(lat)
    w_en = earth.transport_rate_n(lat, h, v)
    d_ie, d_en = _rate_errors(lat, rm_h, rn_h, v)
    F = np.zeros((len(lat), 9, 9))
    F[:, PHI, PHI] = -skew(w_ie + w_en)
    F[:, PHI, :] += d_ie + d_en
    F[:, DV, PHI] = skew(f)
    F[:, DV, DV] = -skew(2.0 * w_ie + w_en)
    F[:, DV, :] += np.matmul(skew(v), 2.0 * d_ie + d_en)
    dg_dh, dg_dlat = gravity_gradients_v(lat, h)
    F[:, 5, 8] -= dg_dh
    F[:, 5, 6] -= dg_dlat
    F[:, 6, 4] = 1.0 / rm_h
    F[:, 6, 8] = -v[:, 1] / rm_h ** 2
    F[:, 7, 3] = 1.0 / (rn_h * cl)
    F[:, 7, 6] = v[:, 0] * tl / (rn_h * cl)
    F[:, 7, 8] = -v[:, 0] / (rn_h ** 2 * cl)
    F[:, 8, 5] = 1.0
    if vertical == VERTICAL_HOLD:
        F[:, list(HELD_STATES), :] = 0.0
    return F


def _rate_errors(lat: NDArray, rm_h: NDArray, rn_h: NDArray, v: NDArray
                 ) -> tuple[NDArray, NDArray]:
    """``d_w_ie`` and ``d_w_en`` as (K, 3, 9) matrices on the error state
    (:func:`moving_error_dynamics`)."""
    w = earth.OMEGA_IE
    sl, cl, tl = np.sin(lat), np.cos(lat), np.tan(lat)
    K = len(lat)
    d_ie = np.zeros((K, 3, 9))
    d_ie[:, 1, 6] = -w * sl
    d_ie[:, 2, 6] = w * cl
    d_en = np.zeros((K, 3, 9))
    d_en[:, 0, 4] = -1.0 / rm_h
    d_en[:, 0, 8] = v[:, 1] / rm_h ** 2
    d_en[:, 1, 3] = 1.0 / rn_h
    d_en[:, 1, 8] = -v[:, 0] / rn_h ** 2
    d_en[:, 2, 3] = tl / rn_h
    d_en[:, 2, 6] = v[:, 0] / (rn_h * cl * cl)
    d_en[:, 2, 8] = -v[:, 0] * tl / rn_h ** 2
    return d_ie, d_en


def gravity_gradients_v(lat: NDArray, h: NDArray) -> tuple[NDArray, NDArray]:
    """:func:`_gravity_gradients` for arrays of latitude and height."""
    dg_dh = earth.normal_gravity(lat, h + 0.5) - earth.normal_gravity(lat, h - 0.5)
    dlat = 1e-4
    dg_dlat = (earth.normal_gravity(lat + dlat, h)
               - earth.normal_gravity(lat - dlat, h)) / (2 * dlat)
    return dg_dh, dg_dlat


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

    def run(self, u: NDArray, x0: NDArray, drive: NDArray | None = None) -> NDArray:
        """States after each of K steps.

        Parameters
        ----------
        u : (K, m, ...) ndarray
            Mean input over each step (trailing axes: independent columns).
        x0 : (n, ...) ndarray
            State at the start of the first step.
        drive : (K, n, ...) ndarray, optional
            Added to the state at the end of each step (``x_{k+1} = Phi x_k + Gamma u_k +
            drive_k``).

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
        if drive is not None:
            b = b + np.matmul(self.Vinv, np.asarray(drive, dtype=float).reshape(K, -1, b.shape[2]))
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

    Attributes
    ----------
    F, G : (9, 9), (9, 6) ndarray
        The continuous model of :func:`error_dynamics`.
    active : (n,) ndarray
        Indices of the states that evolve (:func:`active_states`).
    x : (9,) ndarray
        The state at the end of the last step.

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

    @property
    def F_active(self) -> NDArray:
        """State matrix restricted to the active states, (n, n)."""
        return self._Fa

    @property
    def G_active(self) -> NDArray:
        """Input matrix restricted to the active states, (n, 6)."""
        return self._Ga

    def propagator(self, h: float) -> ModalPropagator:
        """The (cached) discretisation for a step of ``h`` seconds."""
        key = round(float(h), 12)
        p = self._props.get(key)
        if p is None:
            p = ModalPropagator(self._Fa, self._Ga, key)
            self._props[key] = p
        return p

    def step(self, incr: ArrayLike, h: float | None = None, moments: ArrayLike | None = None
             ) -> NDArray:
        """Advance over K grid steps and return the states at their ends.

        Parameters
        ----------
        incr : (K, 6) array_like
            Exact integral over each step of ``(eps_n, nabla_n)``: gyro error angle [rad]
            and accelerometer error velocity [m/s] in ENU.
        h : float, optional
            Step length [s] (default ``step_s``; a shorter one for a final partial step).
        moments : (K, 6) array_like, optional
            First moments ``sum (h/2 - tau) a`` of the impulses ``a`` within each step
            (``tau`` into the step): the state gets ``F G moment`` more than the step-mean
            input gives, to first order in ``F h``
            (:meth:`rins_analytic.inputs.NavErrorInputs.steps_with_moments`).

        Returns
        -------
        x : (K, 9) ndarray
        """
        h = self.step_s if h is None else float(h)
        incr = np.asarray(incr, dtype=float)
        drive = None if moments is None else \
            np.asarray(moments, dtype=float) @ (self._Fa @ self._Ga).T
        xa = self.propagator(h).run(incr / h, self.x[self.active], drive)
        out = np.zeros((len(incr), 9))
        out[:, self.active] = xa
        if len(incr):
            self.x = out[-1].copy()
            self.steps += len(incr)
        return out


# --------------------------------------------------------------------------- position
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


__all__ = ["STATE_NAMES", "PHI", "DV", "I_DLAT", "I_DLON", "I_DH", "I_DVU", "HELD_STATES",
           "error_dynamics", "moving_error_dynamics", "active_states", "van_loan", "van_loan_noise", "ModalPropagator",
           "LinearErrorModel", "position_errors_m", "enu_from_position_states"]
