"""The paper's closed-form latitude error of the rotating INS (ROS-free).

Kim et al. (2018), section III.3: the latitude error of a stationary INS to a
*constant* navigation-frame gyro error (the classical responses, Britting 1971),
to the same error modulated by ``sin(w_R t)`` and ``cos(w_R t)`` (what a body-fixed
error becomes while the block turns at ``w_R`` about a fixed axis, Tables 1-2), and
their superposition over the sequence's switching times by the Laplace shift
theorem (eq. 21: ``L{f(t-a) u(t-a)} = e^{-as} F(s)``).

Step responses (unit input from t = 0; ``W`` Earth rate, ``w_s`` Schuler frequency,
``w_f = W sin L`` Foucault frequency, ``A = w_s + w_f``, ``B = w_s - w_f``):

* east  (eq. 16): ``dL = -(sin(W t)/W - sin(w_s t) cos(w_f t)/w_s)``
* north (eq. 35): ``dL = -(sin L (1 - cos(W t))/W - sin(w_s t) sin(w_f t)/w_s)``
  (the printed eq. 35 is garbled; this reading matches the linear model to 0.5 %
  of its peak over 24 h, the opposite sign of the Schuler term misses by 10 %)
* up (not in the paper, derived the same way: with the Schuler loop in quasi-static
  balance ``dL'' = -W^2 dL - W (eps_N sin L - eps_U cos L)``, and the up gyro
  excites the Schuler loop only at order ``W / w_s``):
  ``dL = cos L (1 - cos(W t))/W``

Modulated responses: the exact convolution of the step response's impulse response
with ``sin(w_R t)`` or ``cos(w_R t)`` (eqs. 17, 19, 36, 38 without their
``A ~ w_s`` simplification; the paper's further simplifications (18), (20), (37),
(39) drop terms of relative order ``(w_s / w_R)^2`` and are not needed: the exact
form is as cheap). Superposition (eqs. 22-28, 40-46): every stop and every
constant-rate turn of the schedule contributes ``c_0 + c_c cos(w_R tau) +
c_s sin(w_R tau)`` per navigation axis, switched on at the piece start and off at
its end; the off-switch of a turn of duration ``T`` re-expands the sinusoids at the
end time (for ``w_R T = pi``, the paper's 15 s turns, that is the "+" pairing of
eqs. 25 and 42). The sums are evaluated as the paper's eq. (28) does: each mode
``sin(w (t - t_e))`` is expanded into ``sin(w t) cos(w t_e) - cos(w t) sin(w t_e)``
and the coefficients accumulated over the switching times up to ``t`` (eqs. 29-34,
44-46), so the cost is one cumulative sum, whatever the number of cycles.

The body-frame gyro errors covered are those constant within a schedule piece:
bias, and scale factor and misalignment times the turn rate (``Gsf_ij w_R``,
Table 2). Earth-rate and g-dependent terms of the error model are outside the
paper's analysis; the linear model (:mod:`rins_analytic.dynamics`) has every term.
"""
from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rins_common import earth
from rins_common.rotation import quat_conj, quat_from_axis_angle, quat_mul, quat_rotate
from rins_common.units import NS
from rins_kinematics.schedule import PHASE_TURN, Schedule

AXES: tuple[str, ...] = ("e", "n", "u")
KINDS: tuple[str, ...] = ("const", "cos", "sin")
#: Inputs the paper keeps for Fig. 2 (eq. 27: the constant part of the e-axis bias).
PAPER_FIG2: frozenset = frozenset({("e", "const")})
#: Inputs the paper keeps for Fig. 3 (eqs. 40-43: the sine-modulated n-axis error).
PAPER_FIG3: frozenset = frozenset({("n", "sin")})


@dataclass(frozen=True)
class Modal:
    """``f(t) = sum_m a_m sin(w_m t) + b_m cos(w_m t)`` for ``t >= 0`` (0 before).

    A term with ``w_m = 0`` is a constant ``b_m``.
    """

    w: NDArray
    a: NDArray
    b: NDArray

    def __call__(self, t: ArrayLike) -> NDArray:
        t = np.asarray(t, dtype=float)
        wt = np.multiply.outer(t, self.w)
        out = np.sin(wt) @ self.a + np.cos(wt) @ self.b
        return np.where(t >= 0, out, 0.0)

    def scaled(self, k: float) -> Modal:
        return Modal(self.w, self.a * k, self.b * k)


@dataclass(frozen=True)
class Frequencies:
    """Earth, Schuler and Foucault frequencies at a site [rad/s]."""

    lat_rad: float
    earth: float
    schuler: float
    foucault: float

    @classmethod
    def at(cls, lat_rad: float, height_m: float = 0.0, coupled: bool = False
           ) -> Frequencies:
        """Frequencies at a site. ``coupled=True`` replaces ``w_s`` by
        ``sqrt(w_s^2 + w_f^2)``, the Schuler frequency of the horizontal loop with the
        Earth-rate coupling the classical responses neglect (the exact modes are
        ``sqrt(w_s^2 + w_f^2) +- w_f``); the paper uses ``w_s``."""
        ws = 2.0 * math.pi / earth.schuler_period_s(lat_rad, height_m)
        wf = earth.OMEGA_IE * math.sin(lat_rad)
        if coupled:
            ws = math.hypot(ws, wf)
        return cls(lat_rad, earth.OMEGA_IE, ws, wf)


def step_response(axis: str, fr: Frequencies) -> Modal:
    """Latitude error [rad] per unit constant ENU gyro error [rad/s] from t = 0.

    ``axis`` is ``e`` (eq. 16), ``n`` (eq. 35) or ``u`` (derived, see module doc).
    ``sin(w_s t) cos(w_f t) = (sin(A t) + sin(B t)) / 2`` and
    ``sin(w_s t) sin(w_f t) = (cos(B t) - cos(A t)) / 2``.
    """
    W, ws, wf = fr.earth, fr.schuler, fr.foucault
    A, B = ws + wf, ws - wf
    sl, cl = math.sin(fr.lat_rad), math.cos(fr.lat_rad)
    if axis == "e":
        return Modal(np.array([W, A, B]),
                     np.array([-1.0 / W, 0.5 / ws, 0.5 / ws]), np.zeros(3))
    if axis == "n":
        return Modal(np.array([0.0, W, B, A]), np.zeros(4),
                     np.array([-sl / W, sl / W, 0.5 / ws, -0.5 / ws]))
    if axis == "u":
        return Modal(np.array([0.0, W]), np.zeros(2), np.array([cl / W, -cl / W]))
    raise ValueError(f"axis must be one of {AXES}, got {axis!r}")


def modulated_response(step: Modal, w_r: float, kind: str) -> Modal:
    """Response to the input ``cos(w_r t) u(t)`` or ``sin(w_r t) u(t)`` [per unit].

    Exact convolution of the impulse response ``k = step'`` with the modulation
    (eqs. 17, 19, 36, 38 in full). With ``k(tau) = sum w (a cos(w tau) - b sin(w tau))``:

    * ``int cos(w s) cos(r (t-s)) ds = (w sin(w t) - r sin(r t)) / (w^2 - r^2)``
    * ``int sin(w s) cos(r (t-s)) ds = w (cos(w t) - cos(r t)) / (r^2 - w^2)``
    * ``int cos(w s) sin(r (t-s)) ds = r (cos(w t) - cos(r t)) / (r^2 - w^2)``
    * ``int sin(w s) sin(r (t-s)) ds = (r sin(w t) - w sin(r t)) / (r^2 - w^2)``
    """
    if kind not in ("cos", "sin"):
        raise ValueError(f"kind must be 'cos' or 'sin', got {kind!r}")
    r = float(w_r)
    ws, as_, bs = [], [], []
    for w, a, b in zip(step.w, step.a, step.b):
        if w == 0.0:
            continue            # constants have no derivative: no impulse response
        ca, cb = w * a, -w * b  # k = ca cos(w t) + cb sin(w t)
        d = r * r - w * w
        if kind == "cos":
            # ca * (w sin wt - r sin rt)/(w^2 - r^2) + cb * w (cos wt - cos rt)/d
            ws += [w, r, w, r]
            as_ += [-ca * w / d, ca * r / d, 0.0, 0.0]
            bs += [0.0, 0.0, cb * w / d, -cb * w / d]
        else:
            # ca * r (cos wt - cos rt)/d + cb * (r sin wt - w sin rt)/d
            ws += [w, r, w, r]
            as_ += [cb * r / d, -cb * w / d, 0.0, 0.0]
            bs += [0.0, 0.0, ca * r / d, -ca * r / d]
    return Modal(np.array(ws), np.array(as_), np.array(bs))


@dataclass(frozen=True)
class Piece:
    """One stop or constant-rate turn of the schedule, in absolute time."""

    t0_s: float
    t1_s: float
    rate_rad_s: float          # 0 at stops
    const_n: NDArray           # (3,) ENU error constant over the piece [rad/s]
    cos_n: NDArray             # (3,) coefficient of cos(rate (t - t0))
    sin_n: NDArray             # (3,) coefficient of sin(rate (t - t0))


def _cycle_pieces(schedule: Schedule, bias_b: NDArray, k_b: NDArray, asym_b: NDArray,
                  dyn_b: NDArray) -> list[tuple]:
    """``(t0_s, t1_s, rate, parallel, cos, sin)`` of each piece of one cycle, times from
    the cycle start (the gyro terms as in :func:`pieces`, SI arrays)."""
    p = schedule.pieces
    local = []
    for i in range(len(p.start_ns)):
        turn = p.phase[i] == PHASE_TURN
        if turn and p.accel[i] != 0.0:
            raise ValueError("the closed form needs constant-rate turns; this schedule has "
                             "acceleration-limited turns")
        if turn and p.inner_ratio[i] != 0.0:
            raise ValueError("the closed form needs single-axis turns; this schedule has "
                             "simultaneous two-axis turns")
        a = p.axis_v[i]
        rate = float(p.rate0[i]) if turn else 0.0
        q0 = quat_mul(quat_from_axis_angle(a, p.theta0[i]), p.q_turn0[i])
        omega_b = quat_rotate(quat_conj(q0), a) * rate       # turn rate in IMU axes
        e_b = (bias_b + k_b @ omega_b + 0.5 * asym_b * np.abs(omega_b)
               + dyn_b @ (np.abs(omega_b) * omega_b))
        v0 = quat_rotate(q0, e_b)
        par = a * float(a @ v0)
        local.append((p.start_ns[i] / NS, p.end_ns[i] / NS, rate, par, v0 - par,
                      np.cross(a, v0)))
    return local


def pieces(schedule: Schedule, duration_s: float, bias_b: ArrayLike,
           k_b: ArrayLike | None = None, asym_b: ArrayLike | None = None,
           dyn_b: ArrayLike | None = None) -> list[Piece]:
    """The ENU gyro error of each schedule piece up to ``duration_s`` (Tables 1-2).

    Parameters
    ----------
    schedule : Schedule
        Indexing schedule (constant-rate turns only: an acceleration-limited turn has
        no sine/cosine form and raises ``ValueError``).
    duration_s : float
        End of the evaluation [s].
    bias_b : (3,) array_like
        Gyro bias in IMU axes [rad/s].
    k_b : (3, 3) array_like, optional
        Scale factor (diagonal) and misalignment (off-diagonal, row i column j =
        ``Gsf_ij``) matrix [-]: gyro i reads an extra ``sum_j k_ij w_j``.
    asym_b : (3,) array_like, optional
        Scale-factor asymmetry [-]: gyro i reads an extra ``asym_i / 2 |w_i|``.
    dyn_b : (3, 3) array_like, optional
        Dynamic misalignment [s/rad]: gyro i reads an extra ``sum_j D_ij |w_j| w_j``.

    Notes
    -----
    The vehicle frame is ENU (moored, heading east: ``rot_n_vehicle = I``). In a
    turn about the fixed ENU axis ``a`` at rate ``w_R`` a body-fixed error ``e``
    seen in ENU is ``a (a.v0) + cos(w_R tau) (v0 - a (a.v0)) + sin(w_R tau) a x v0``
    with ``v0`` its ENU value at the turn start (the rows of Tables 1 and 2).
    """
    bias_b = np.asarray(bias_b, dtype=float)
    k_b = np.zeros((3, 3)) if k_b is None else np.asarray(k_b, dtype=float)
    asym_b = np.zeros(3) if asym_b is None else np.asarray(asym_b, dtype=float)
    dyn_b = np.zeros((3, 3)) if dyn_b is None else np.asarray(dyn_b, dtype=float)
    p = schedule.pieces
    out: list[Piece] = []
    if schedule.cycle_ns == 0:
        v = quat_rotate(p.q_turn0[0], bias_b)
        return [Piece(0.0, float(duration_s), 0.0, v, np.zeros(3), np.zeros(3))]
    cycle_s = schedule.cycle_ns / NS
    n_cycles = int(math.ceil(duration_s / cycle_s))
    local = _cycle_pieces(schedule, bias_b, k_b, asym_b, dyn_b)
    for c in range(n_cycles):
        base = c * cycle_s
        for t0, t1, rate, par, cc, ss in local:
            if base + t0 >= duration_s:
                break
            if rate == 0.0:
                out.append(Piece(base + t0, base + t1, 0.0, par + cc, np.zeros(3),
                                 np.zeros(3)))
            else:
                out.append(Piece(base + t0, base + t1, rate, par, cc, ss))
    return out


class ClosedForm:
    """Superposed closed-form latitude error (eqs. 22-28, 40-46) of a set of pieces.

    Parameters
    ----------
    fr : Frequencies
        Site frequencies.
    pieces : sequence of Piece
        From :func:`pieces`.
    include : iterable of (axis, kind), optional
        Inputs to keep, e.g. :data:`PAPER_FIG2` for the paper's eq. (27); default all.
    """

    def __init__(self, fr: Frequencies, pieces: Iterable[Piece],
                 include: Iterable[tuple[str, str]] | None = None):
        self.fr = fr
        keep = set(include) if include is not None else {(a, k) for a in AXES for k in KINDS}
        steps = {ax: step_response(ax, fr) for ax in AXES}
        mods: dict[tuple[str, str, float], Modal] = {}
        te, w, a, b = [], [], [], []

        def add(t_e: float, modal: Modal, coef: float) -> None:
            if coef == 0.0:
                return
            te.append(np.full(len(modal.w), t_e))
            w.append(modal.w)
            a.append(modal.a * coef)
            b.append(modal.b * coef)

        def mod(ax: str, kind: str, rate: float) -> Modal:
            key = (ax, kind, rate)
            if key not in mods:
                mods[key] = modulated_response(steps[ax], rate, kind)
            return mods[key]

        for pc in pieces:
            T = pc.t1_s - pc.t0_s
            for j, ax in enumerate(AXES):
                if (ax, "const") in keep:
                    add(pc.t0_s, steps[ax], pc.const_n[j])
                    add(pc.t1_s, steps[ax], -pc.const_n[j])
                if pc.rate_rad_s == 0.0:
                    continue
                r = pc.rate_rad_s
                cc = pc.cos_n[j] if (ax, "cos") in keep else 0.0
                ss = pc.sin_n[j] if (ax, "sin") in keep else 0.0
                add(pc.t0_s, mod(ax, "cos", r), cc)
                add(pc.t0_s, mod(ax, "sin", r), ss)
                # switch-off at t1: cc cos(r (T + s)) + ss sin(r (T + s)), s = t - t1
                cT, sT = math.cos(r * T), math.sin(r * T)
                add(pc.t1_s, mod(ax, "cos", r), -(cc * cT + ss * sT))
                add(pc.t1_s, mod(ax, "sin", r), -(-cc * sT + ss * cT))
        if te:
            te_a, w_a = np.concatenate(te), np.concatenate(w)
            a_a, b_a = np.concatenate(a), np.concatenate(b)
        else:
            te_a = w_a = a_a = b_a = np.zeros(0)
        # eq. (28)-style accumulation per distinct frequency
        self._groups = []
        for f in np.unique(w_a):
            sel = w_a == f
            order = np.argsort(te_a[sel], kind="stable")
            t_s = te_a[sel][order]
            aa, bb = a_a[sel][order], b_a[sel][order]
            c, s = np.cos(f * t_s), np.sin(f * t_s)
            X = np.cumsum(aa * c + bb * s)   # coefficient of sin(f t)
            Y = np.cumsum(bb * c - aa * s)   # coefficient of cos(f t)
            self._groups.append((f, t_s, X, Y))

    def latitude_error_rad(self, t_s: ArrayLike) -> NDArray:
        """Latitude error [rad] at the times ``t_s`` [s] (any order)."""
        t = np.atleast_1d(np.asarray(t_s, dtype=float))
        out = np.zeros(len(t))
        for f, t_e, X, Y in self._groups:
            idx = np.searchsorted(t_e, t, side="right") - 1
            ok = idx >= 0
            out[ok] += np.sin(f * t[ok]) * X[idx[ok]] + np.cos(f * t[ok]) * Y[idx[ok]]
        return out


def latitude_error_m(schedule: Schedule, lat_rad: float, height_m: float, t_s: ArrayLike,
                     bias_b: ArrayLike, k_b: ArrayLike | None = None,
                     include: Iterable[tuple[str, str]] | None = None,
                     asym_b: ArrayLike | None = None, dyn_b: ArrayLike | None = None,
                     coupled: bool = False) -> NDArray:
    """Closed-form latitude error in metres (``dlat (M + h)``) at ``t_s`` [s].

    See :func:`pieces` for the gyro terms (SI), :class:`ClosedForm` for ``include``,
    :meth:`Frequencies.at` for ``coupled``.
    """
    t = np.atleast_1d(np.asarray(t_s, dtype=float))
    end = float(t.max()) if len(t) else 0.0
    fr = Frequencies.at(lat_rad, height_m, coupled)
    cf = ClosedForm(fr, pieces(schedule, end + 1e-9, bias_b, k_b, asym_b, dyn_b), include)
    rm_h, _ = earth.principal_radii(lat_rad, height_m)
    return cf.latitude_error_rad(t) * float(rm_h)


@dataclass(frozen=True)
class GyroTerms:
    """The gyro error terms the closed form covers, in SI (IMU axes).

    ``bias`` [rad/s], ``k`` scale factor + misalignment [-], ``asym`` [-], ``dyn``
    [s/rad]; ``other`` names the scenario's error terms outside the closed form.
    """

    bias: NDArray
    k: NDArray
    asym: NDArray
    dyn: NDArray
    other: tuple[str, ...]

    @classmethod
    def from_imu(cls, imu) -> GyroTerms:
        """From a resolved :class:`rins_imu_sim.config.ImuConfig` (random constants drawn,
        e.g. :func:`rins_analytic.inputs.deterministic_config`)."""
        from rins_common.config import misalignment_matrix
        from rins_common.units import ARCSEC, DEG_H, DEG_S, PPM

        g, a = imu.gyro, imu.accel
        k = misalignment_matrix(g.misalignment_arcsec, ARCSEC)
        k[np.diag_indices(3)] = np.asarray(g.scale_factor_ppm) * PPM
        dyn = misalignment_matrix(g.dynamic_misalignment_arcsec_per_deg_s, ARCSEC / DEG_S)
        other = []
        for name in ("g_sensitivity_deg_h_per_g", "bias_tc_deg_h_per_degc",
                     "scale_factor_tc_ppm_per_degc"):
            if any(getattr(g, name)):
                other.append(f"imu.gyro.{name}")
        if any(g.g_sensitivity_cross_deg_h_per_g.values()):
            other.append("imu.gyro.g_sensitivity_cross_deg_h_per_g")
        for name in ("bias_ug", "scale_factor_ppm", "scale_factor_asymmetry_ppm",
                     "quadratic_ug_per_g2", "bias_tc_ug_per_degc",
                     "scale_factor_tc_ppm_per_degc"):
            if any(getattr(a, name)):
                other.append(f"imu.accel.{name}")
        if any(a.misalignment_arcsec.values()):
            other.append("imu.accel.misalignment_arcsec")
        return cls(np.asarray(g.bias_deg_h) * DEG_H, k,
                   np.asarray(g.scale_factor_asymmetry_ppm) * PPM, dyn, tuple(other))

    @property
    def any(self) -> bool:
        return bool(np.any(self.bias) or np.any(self.k) or np.any(self.asym)
                    or np.any(self.dyn))


def cycle_times_s(schedule: Schedule, duration_s: float) -> NDArray:
    """The once-per-cycle evaluation times the paper plots: ``0, T, 2T, ... <= duration``
    (hourly for a schedule without rotation)."""
    period = schedule.cycle_ns / NS if schedule.cycle_ns else 3600.0
    n = int(math.floor(duration_s / period + 1e-9))
    return np.arange(n + 1) * period


__all__ = ["Modal", "Frequencies", "GyroTerms", "step_response", "modulated_response", "Piece", "pieces",
           "ClosedForm", "latitude_error_m", "cycle_times_s", "PAPER_FIG2", "PAPER_FIG3",
           "AXES", "KINDS"]
