"""Which error term survives which rotation scheme: unit-term responses of the linear
model, vectorised over terms (ROS-free).

The linear error model (:mod:`rins_analytic.dynamics`) is linear in its input, and the
IMU error model (:mod:`rins_imu_sim.model`) is linear in each error coefficient (bias,
scale factor and its asymmetry, misalignment, dynamic misalignment, g-sensitivity,
quadratic term), so the position error of a sensor with coefficients ``c`` is
``sum_i c_i r_i(t)`` with ``r_i`` the response to one *unit* of term i alone. Products of
two coefficients (a scale factor acting on a misalignment's reading) are second order
and dropped: for navigation-grade values (ppm times arcsec) they are 1e-11 of a term.

:data:`TERMS` is the catalogue: one :class:`Term` per error coefficient, named
``<sensor>.<kind>.<component>`` (``gyro.bias.x``, ``gyro.misalignment.xz``,
``accel.bias.y``), each with a documented unit (``0.01 deg/h``, ``1 ppm``, ...).
:func:`unit_responses` drives the model with every term's unit input at once: the
schedule's truth is computed once, each term's ENU input once per cycle (periodic), and
the propagation runs all terms as columns of one modal filter.
"""
from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace

import numpy as np
import scipy.signal
from numpy.typing import NDArray

from rins_common import earth
from rins_common.config import MISALIGNMENT_KEYS
from rins_common.conventions import VERTICAL_HOLD
from rins_common.errors import UserError
from rins_common.site import Site
from rins_imu_sim.config import AccelConfig, GyroConfig, ImuConfig

from .dynamics import I_DLAT, I_DLON, LinearErrorModel
from .inputs import NavErrorInputs, TruthSamples, samples_per_step

_AXES3 = ("x", "y", "z")


@dataclass(frozen=True)
class Term:
    """One error coefficient of the IMU model.

    Attributes
    ----------
    name : str
        ``<sensor>.<kind>.<component>``, e.g. ``gyro.misalignment.xz``.
    sensor : {"gyro", "accel"}
    key : str
        The ``imu.<sensor>.<key>`` scenario key holding the coefficient.
    component : str
        ``x``/``y``/``z`` (a per-axis key) or a misalignment pair ``xy`` ... ``zy``.
    unit : float
        One unit of the term, in the key's unit (e.g. 0.01 for ``0.01 deg/h``).
    unit_label : str
        The unit for humans and the JSON (``"0.01 deg/h"``).
    """

    name: str
    sensor: str
    key: str
    component: str
    unit: float
    unit_label: str

    @property
    def scenario_key(self) -> str:
        """Dotted scenario key of the coefficient (``--set`` form)."""
        if self.component in _AXES3:
            return f"imu.{self.sensor}.{self.key}"
        return f"imu.{self.sensor}.{self.key}.{self.component}"

    def value_of(self, imu: ImuConfig) -> float:
        """The coefficient's value in ``imu`` [key unit]."""
        v = getattr(getattr(imu, self.sensor), self.key)
        return float(v[_AXES3.index(self.component)] if self.component in _AXES3
                     else v[self.component])

    def section_with(self, value: float, part: GyroConfig | AccelConfig | None = None):
        """The sensor section (``part``, default all zero) with this coefficient set."""
        part = part if part is not None else (GyroConfig() if self.sensor == "gyro"
                                              else AccelConfig())
        old = getattr(part, self.key)
        if self.component in _AXES3:
            new: object = tuple(value if a == self.component else float(old[i])
                                for i, a in enumerate(_AXES3))
        else:
            new = {k: (value if k == self.component else float(old[k]))
                   for k in MISALIGNMENT_KEYS}
        return replace(part, **{self.key: new})

    def unit_config(self, rate_hz: float) -> ImuConfig:
        """An IMU with this term at one unit and every other term zero."""
        return ImuConfig(rate_hz=rate_hz, **{self.sensor: self.section_with(self.unit)})


def _family(sensor: str, kind: str, key: str, comps: Sequence[str], unit: float,
            label: str) -> list[Term]:
    return [Term(f"{sensor}.{kind}.{c}", sensor, key, c, unit, label) for c in comps]


#: Every deterministic, constant error coefficient of the IMU model, with its unit.
TERMS: tuple[Term, ...] = tuple(
    _family("gyro", "bias", "bias_deg_h", _AXES3, 0.01, "0.01 deg/h")
    + _family("gyro", "scale_factor", "scale_factor_ppm", _AXES3, 1.0, "1 ppm")
    + _family("gyro", "asymmetry", "scale_factor_asymmetry_ppm", _AXES3, 1.0, "1 ppm")
    + _family("gyro", "misalignment", "misalignment_arcsec", MISALIGNMENT_KEYS, 1.0,
              "1 arcsec")
    + _family("gyro", "flexure", "dynamic_misalignment_arcsec_per_deg_s", MISALIGNMENT_KEYS,
              0.01, "0.01 arcsec/(deg/s)")
    + _family("gyro", "g_sensitivity", "g_sensitivity_deg_h_per_g", _AXES3, 0.0001,
              "0.0001 deg/h/g")
    + _family("gyro", "g_sensitivity", "g_sensitivity_cross_deg_h_per_g", MISALIGNMENT_KEYS,
              0.0001, "0.0001 deg/h/g")
    + _family("accel", "bias", "bias_ug", _AXES3, 10.0, "10 ug")
    + _family("accel", "scale_factor", "scale_factor_ppm", _AXES3, 10.0, "10 ppm")
    + _family("accel", "asymmetry", "scale_factor_asymmetry_ppm", _AXES3, 1.0, "1 ppm")
    + _family("accel", "quadratic", "quadratic_ug_per_g2", _AXES3, 10.0, "10 ug/g^2")
    + _family("accel", "misalignment", "misalignment_arcsec", MISALIGNMENT_KEYS, 1.0,
              "1 arcsec"))

_BY_NAME = {t.name: t for t in TERMS}


#: What a :class:`KeyTerm` does to the position in the linear model: first order, or
#: nothing (the block navigates from its own increments, so an error of where the gimbal
#: puts the block enters the reported attitude only; a servo error changes only where
#: the sensor errors point, a product with them).
EFFECT_POSITION = "position"
EFFECT_ATTITUDE = "attitude only"
EFFECT_PRODUCT = "with sensor errors only"
EFFECT_VERTICAL = "vertical channel only"


@dataclass(frozen=True)
class KeyTerm:
    """An error source of the unit other than an IMU coefficient: one scenario key set to
    one unit (gravity field, encoders, gimbal geometry, servo, size effect).

    Attributes
    ----------
    name : str
        Row name, e.g. ``gravity.deflection.xi``.
    key : str
        The dotted scenario key (``--set`` form).
    value : str
        Its value at one unit, as ``--set`` text (YAML: a number or a list).
    unit_label : str
        The unit for humans and the JSON.
    effect : str
        :data:`EFFECT_POSITION`, :data:`EFFECT_ATTITUDE`, :data:`EFFECT_PRODUCT` or
        :data:`EFFECT_VERTICAL` (the horizontal position only through the vertical
        channel, which ``ins.vertical: hold`` keeps).
    """

    name: str
    key: str
    value: str
    unit_label: str
    effect: str

    @property
    def override(self) -> str:
        """The ``--set KEY=VALUE`` item of one unit."""
        return f"{self.key}={self.value}"


def _joint_terms(joint: str) -> list[KeyTerm]:
    k = f"turntable.encoder.{joint}"
    return [KeyTerm(f"encoder.{joint}.scale", f"{k}.scale_ppm", "1", "1 ppm", EFFECT_ATTITUDE),
            KeyTerm(f"encoder.{joint}.harmonic1", f"{k}.harmonic1_arcsec", "1", "1 arcsec",
                    EFFECT_ATTITUDE),
            KeyTerm(f"encoder.{joint}.harmonic2", f"{k}.harmonic2_arcsec", "1", "1 arcsec",
                    EFFECT_ATTITUDE)]


def _vector_terms(prefix: str, key: str, unit: float, label: str, effect: str
                  ) -> list[KeyTerm]:
    out = []
    for i, a in enumerate(_AXES3):
        v = [0.0, 0.0, 0.0]
        v[i] = unit
        out.append(KeyTerm(f"{prefix}.{a}", key, "[" + ", ".join(f"{x:g}" for x in v) + "]",
                           label, effect))
    return out


#: The unit's own error sources as rows of the scheme comparison (issue 14), each alone
#: at one unit; the linear model's position response (docs/design-tools.md).
KEY_TERMS: tuple[KeyTerm, ...] = tuple(
    [KeyTerm("gravity.deflection.xi", "site.gravity.deflection_xi_arcsec", "1", "1 arcsec",
             EFFECT_POSITION),
     KeyTerm("gravity.deflection.eta", "site.gravity.deflection_eta_arcsec", "1", "1 arcsec",
             EFFECT_POSITION),
     KeyTerm("gravity.anomaly", "site.gravity.anomaly_mgal", "10", "10 mGal",
             EFFECT_VERTICAL)]
    + _joint_terms("outer") + _joint_terms("inner")
    + [KeyTerm("gimbal.nonorthogonality", "turntable.geometry.nonorthogonality_arcsec", "1",
               "1 arcsec", EFFECT_ATTITUDE)]
    + _vector_terms("gimbal.base_misalignment", "turntable.geometry.base_misalignment_arcsec",
                    1.0, "1 arcsec", EFFECT_ATTITUDE)
    + _vector_terms("imu.mounting", "imu.mounting_misalignment_arcsec", 1.0, "1 arcsec",
                    EFFECT_ATTITUDE)
    + [KeyTerm(f"accel.size_effect.{a}", f"imu.accel.position_{a}_m",
               "[" + ", ".join("0.01" if b == a else "0" for b in _AXES3) + "]",
               "1 cm along its axis", EFFECT_POSITION) for a in _AXES3]
    + [KeyTerm("servo.settling", "turntable.servo.settling_arcsec", "1", "1 arcsec",
               EFFECT_PRODUCT),
       KeyTerm("servo.ripple", "turntable.servo.ripple_percent", "1", "1 %", EFFECT_PRODUCT)])

_KEY_BY_NAME = {t.name: t for t in KEY_TERMS}


def select_key_terms(names: Iterable[str] | None = None) -> tuple[KeyTerm, ...]:
    """The :data:`KEY_TERMS` named (all for None), in the catalogue's order; names that
    are not key terms are ignored (they are IMU terms, :func:`select_terms`)."""
    if names is None:
        return KEY_TERMS
    wanted = set(names)
    return tuple(t for t in KEY_TERMS if t.name in wanted)


def term(name: str) -> Term:
    """The term of that name (:class:`UserError` naming the allowed ones otherwise)."""
    try:
        return _BY_NAME[name]
    except KeyError:
        raise UserError(f"term {name!r} is not known; allowed: " + ", ".join(_BY_NAME)
                        + (" (a row of the unit's own errors, for schemes only)"
                           if name in _KEY_BY_NAME else "")) from None


def select_terms(names: Iterable[str] | None = None) -> tuple[Term, ...]:
    """The terms named (all of :data:`TERMS` for None), in the catalogue's order."""
    if names is None:
        return TERMS
    wanted = [term(n) for n in names]
    return tuple(t for t in TERMS if t in wanted)


@dataclass(frozen=True)
class Responses:
    """Position-error responses of the linear model to one unit of each term.

    Attributes
    ----------
    terms : tuple of Term
        The C columns.
    t_s : (H,) float
        Times of the decimated history [s] (from 0, every ``history_every_s``).
    north_m, east_m : (H, C) float
        Latitude and longitude error per unit of each term [m] at ``t_s``.
    horizons_s : (J,) float
        The durations the peaks are taken over [s].
    peak_radial_m, peak_lat_m : (J, C) float
        Peak horizontal radial error and peak ``|latitude error|`` per unit over
        ``[0, horizon]`` on the model's grid [m].
    final_north_m, final_east_m : (J, C) float
        The errors at each horizon [m].
    """

    terms: tuple[Term, ...]
    t_s: NDArray
    north_m: NDArray
    east_m: NDArray
    horizons_s: NDArray
    peak_radial_m: NDArray
    peak_lat_m: NDArray
    final_north_m: NDArray
    final_east_m: NDArray


class _Peaks:
    """Running peaks of the unit responses at several horizons (grid-step counts)."""

    def __init__(self, horizons: NDArray, n_cols: int):
        self.h = horizons
        self.radial = np.zeros((len(horizons), n_cols))
        self.lat = np.zeros((len(horizons), n_cols))
        self.north = np.zeros((len(horizons), n_cols))
        self.east = np.zeros((len(horizons), n_cols))

    def update(self, j0: int, north: NDArray, east: NDArray) -> None:
        """Chunk of grid steps ``j0+1 .. j0+K``: (K, C) errors at their ends."""
        k = np.arange(j0 + 1, j0 + 1 + len(north))
        rad = np.hypot(north, east)
        for i, hj in enumerate(self.h):
            sel = k <= hj
            if not np.any(sel):
                continue
            self.radial[i] = np.maximum(self.radial[i], rad[sel].max(axis=0))
            self.lat[i] = np.maximum(self.lat[i], np.abs(north[sel]).max(axis=0))
            if k[0] <= hj <= k[-1]:
                self.north[i], self.east[i] = north[hj - k[0]], east[hj - k[0]]


#: Shortest block of whole cycles the periodic propagation works on [grid steps].
MIN_BLOCK_STEPS: int = 600


def _period_steps(schedule, rate_hz: float, m: int) -> int | None:
    """Grid steps per cycle (``1`` for no rotation), or None when a cycle is not a whole
    number of grid steps (then the inputs are not periodic on the grid)."""
    if schedule.cycle_ns == 0:
        return 1
    samples = schedule.cycle_ns * rate_hz / 1e9
    if abs(samples - round(samples)) > 1e-9 or round(samples) % m:
        return None
    return int(round(samples)) // m


def _modal_periodic(prop, u_cycle: NDArray, n_steps: int, rows: NDArray):
    """Outputs ``rows`` of the state for a periodic input, block of cycles by block.

    With ``z = V^-1 x`` the modal state, each mode obeys ``z_{k+1} = lam z_k + b_k``. For
    an input of period P steps the state after step j of cycle c is
    ``lam^(j+1) z_c + s_j``, with ``s`` the zero-state response over one cycle and the
    cycle-start states ``z_{c+1} = lam^P z_c + s_{P-1}`` (a first-order filter over c).
    Exact algebra of the same recursion as :meth:`ModalPropagator.run`, without running it
    over every step of every cycle.

    Parameters
    ----------
    prop : ModalPropagator
    u_cycle : (P, m, C) float
        Mean input over each step of one period.
    n_steps : int
        Steps to run from the zero state.
    rows : (R,) int
        Active-state indices to output.

    Yields
    ------
    j0 : int
        Index of the block's first step.
    y : (K, R, C) float
        The output rows at the ends of steps ``j0 .. j0 + K - 1``.
    """
    P, C = u_cycle.shape[0], u_cycle.shape[2]
    b = np.einsum("nm,pmc->pnc", prop.Vinv @ prop.gamma, u_cycle)       # (P, n, C)
    lam = prop.lam
    s = np.empty(b.shape, dtype=complex)
    for i, li in enumerate(lam):
        s[:, i], _ = scipy.signal.lfilter([1.0], [1.0, -li], b[:, i], axis=0,
                                          zi=np.zeros((1, C), dtype=complex))
    n_cyc = -(-n_steps // P)
    mu = lam ** P
    zc = np.empty((n_cyc, len(lam), C), dtype=complex)
    drive = np.broadcast_to(s[-1], (n_cyc, len(lam), C))
    for i, mi in enumerate(mu):   # z_0 = 0, z_{c+1} = mu z_c + s_{P-1}
        zc[1:, i], _ = scipy.signal.lfilter([1.0], [1.0, -mi], drive[:-1, i], axis=0,
                                            zi=np.zeros((1, C), dtype=complex))
    zc[0] = 0.0
    pw = lam[None, :] ** np.arange(1, P + 1)[:, None]                     # (P, n)
    Vr = prop.V[rows]                                                     # (R, n)
    A = Vr[None, :, :] * pw[:, None, :]                                   # (P, R, n)
    Sr = np.einsum("rn,pnc->prc", Vr, s)                                  # (P, R, C)
    per_block = max(1, MIN_BLOCK_STEPS * 12 // P)
    for c0 in range(0, n_cyc, per_block):
        c1 = min(n_cyc, c0 + per_block)
        y = (np.einsum("prn,knc->kprc", A, zc[c0:c1]) + Sr[None]).real
        y = y.reshape(-1, len(rows), C)
        j0 = c0 * P
        yield j0, y[:max(0, min(len(y), n_steps - j0))]


def unit_responses(schedule, site: Site, terms: Sequence[Term], duration_s: float,
                   rate_hz: float = 100.0, step_s: float = 1.0, vertical: str = VERTICAL_HOLD,
                   horizons_s: Sequence[float] | None = None, history_every_s: float = 60.0,
                   chunk_steps: int = 7200) -> Responses:
    """The linear model's position error per unit of each term, all terms at once.

    Parameters
    ----------
    schedule : rins_kinematics.schedule.Schedule
    site : Site
    terms : sequence of Term
        The C columns (:data:`TERMS` or a selection).
    duration_s : float
        Span [s]; the model runs whole grid steps up to it.
    rate_hz : float
        IMU sample rate the inputs are formed at [Hz].
    step_s : float
        Grid step [s], rounded to whole samples.
    vertical : {"hold", "free"}
    horizons_s : sequence of float, optional
        Durations to take peaks over (default: ``[duration_s]``).
    history_every_s : float
        Spacing of the returned history [s] (rounded to whole grid steps).
    chunk_steps : int
        Grid steps per vectorised chunk (bounds memory; the result does not depend on it).
    """
    m = samples_per_step(rate_hz, step_s)
    h = m / rate_hz
    n_steps = int(math.floor(duration_s / h + 1e-9))
    hz = np.array([duration_s] if horizons_s is None else list(horizons_s), dtype=float)
    hz_steps = np.minimum(np.floor(hz / h + 1e-9).astype(np.int64), n_steps)
    model = LinearErrorModel(site, h, vertical)
    prop = model.propagator(h)
    active = list(model.active)
    i_lat, i_lon = active.index(I_DLAT), active.index(I_DLON)
    rm_h, rn_h = (float(r) for r in earth.principal_radii(site.lat_rad, site.height_m))
    shared = TruthSamples(schedule, site, rate_hz)
    inputs = [NavErrorInputs(schedule, site, t.unit_config(rate_hz), m, shared) for t in terms]
    every = max(1, int(round(history_every_s / h)))
    peaks = _Peaks(hz_steps, len(terms))
    hist_t, hist_n, hist_e = [0.0], [np.zeros(len(terms))], [np.zeros(len(terms))]
    for j0, y in _blocks(prop, inputs, _period_steps(schedule, rate_hz, m), n_steps, h,
                         np.array([i_lat, i_lon]), chunk_steps):
        north = y[:, 0] * rm_h
        east = y[:, 1] * rn_h * math.cos(site.lat_rad)
        peaks.update(j0, north, east)
        k = np.arange(j0 + 1, j0 + 1 + len(y))
        keep = np.nonzero(k % every == 0)[0]
        hist_t.extend((k[keep] * h).tolist())
        hist_n.extend(north[keep])
        hist_e.extend(east[keep])
    return Responses(terms=tuple(terms), t_s=np.array(hist_t), north_m=np.array(hist_n),
                     east_m=np.array(hist_e), horizons_s=hz_steps * h,
                     peak_radial_m=peaks.radial, peak_lat_m=peaks.lat,
                     final_north_m=peaks.north, final_east_m=peaks.east)


def _blocks(prop, inputs, period: int | None, n_steps: int, h: float, rows: NDArray,
            chunk_steps: int):
    """``(j0, (K, R, C) output rows)`` blocks of the run: periodic algebra
    (:func:`_modal_periodic`) when the inputs repeat on the grid, else chunk by chunk."""
    if period is not None:
        P = period * max(1, -(-MIN_BLOCK_STEPS // period))      # whole cycles per block
        u = np.stack([src.steps(0, P) for src in inputs], axis=-1) / h
        yield from _modal_periodic(prop, u, n_steps, rows)
        return
    x = np.zeros((len(prop.lam), len(inputs)))
    for j0 in range(0, n_steps, chunk_steps):
        j1 = min(n_steps, j0 + chunk_steps)
        xs = prop.run(np.stack([src.steps(j0, j1) for src in inputs], axis=-1) / h, x)
        x = xs[-1]
        yield j0, xs[:, rows]


__all__ = ["Term", "TERMS", "term", "select_terms", "Responses", "unit_responses",
           "KeyTerm", "KEY_TERMS", "select_key_terms", "EFFECT_POSITION", "EFFECT_ATTITUDE",
           "EFFECT_PRODUCT", "EFFECT_VERTICAL"]
