"""Error budget of a scenario's sensor specification against a radial-error target
(ROS-free): what ``./rins budget`` computes.

Deterministic terms (every non-zero coefficient of :data:`rins_analytic.schemes.TERMS` in
the scenario) come from the linear model's per-unit responses times the scenario's
values; their sum, with signs, is the superposition, and the scenario's deterministic
error with every term together (also the temperature and lever-arm terms and the initial
errors, which are not in the catalogue) is :func:`rins_analytic.runner.run_linear_model`
on the scenario with its random parts off. The difference is the *unallocated* part.

Random terms (:data:`RANDOM_TERMS`: the 1-sigma random constants and the noise terms of
:data:`rins_imu_sim.config.NOISE_TERMS` but quantization) come from
:class:`rins_analytic.covariance.CovarianceTracker`, each term alone; the terms are
independent, so their horizontal covariances add.

The radial error's quantile: for a 2-D Gaussian horizontal error with covariance ``P``
(eigenvalues ``s1^2 >= s2^2``) the P-quantile of ``|n|`` is ``s1 k_P(s2/s1)`` with
``k_P`` the exact quantile of the Hoyt distribution (:func:`radial_quantile`, by 1-D
quadrature; ``k_P(1) = sqrt(-2 ln(1-P))``, Rayleigh, ``k_P(0)`` the 1-D two-sided
quantile). The total of a deterministic error ``d`` and the random one is bounded by the
triangle inequality, ``q_P(|d + n|) <= |d| + q_P(|n|)``: that is the total reported and
the quantity the allocation meets (conservative).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import lru_cache
from types import SimpleNamespace

import numpy as np
import scipy.optimize
import scipy.special
import scipy.stats
from numpy.typing import NDArray

from rins_common.errors import UserError
from rins_imu_sim.config import NOISE_TERMS, QUANTIZATION, AccelConfig, GyroConfig, ImuConfig
from rins_imu_sim.model import CONSTANT_TERMS

from .schemes import TERMS, Term, unit_responses

#: Relative margin kept below the target by the allocation: the budget's peaks are taken
#: on its grid (``grid_s``), the check of the allocation on the 1 s model grid.
GRID_MARGIN: float = 0.005


# -- the radial-error quantile ----------------------------------------------------------
_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(256)


def _hoyt_cdf(r: NDArray, rho: NDArray) -> NDArray:
    """``P(sqrt(z1^2 + rho^2 z2^2) <= r)`` for independent standard normals z1, z2.

    ``2 int_0^L phi(z) (2 Phi(sqrt(r^2 - rho^2 z^2)) - 1) dz`` with ``L = min(r/rho, 12)``,
    substituted ``z = L sin(theta)`` (smooth at the end point) and integrated by 256-point
    Gauss-Legendre; ``rho = 0`` is the 1-D ``2 Phi(r) - 1``. Broadcasts ``r`` and ``rho``.
    """
    r, rho = np.broadcast_arrays(np.asarray(r, float), np.asarray(rho, float))
    lim = np.minimum(r / np.maximum(rho, 1e-300), 12.0)[..., None]
    th = 0.25 * np.pi * (_NODES + 1.0)
    z = lim * np.sin(th)
    arg = np.sqrt(np.maximum(r[..., None] ** 2 - (rho[..., None] * z) ** 2, 0.0))
    f = scipy.stats.norm.pdf(z) * (2.0 * scipy.special.ndtr(arg) - 1.0) * lim * np.cos(th)
    out = 2.0 * 0.25 * np.pi * (f * _WEIGHTS).sum(axis=-1)
    return np.where(rho > 0, out, 2.0 * scipy.special.ndtr(r) - 1.0)


@lru_cache(maxsize=8)
def _k_table(p: float, n: int = 201) -> tuple[NDArray, NDArray]:
    """``(rho (n,), k_P(rho) (n,))``: the Hoyt quantile per unit major 1-sigma (bisection,
    all ``rho`` at once, to 1e-13)."""
    rho = np.linspace(0.0, 1.0, n)
    lo = np.full(n, scipy.stats.norm.ppf((1 + p) / 2) * 0.999)
    hi = np.full(n, math.sqrt(-2 * math.log1p(-p)) * 1.001)
    for _ in range(48):
        mid = 0.5 * (lo + hi)
        below = _hoyt_cdf(mid, rho) < p
        lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
    return rho, 0.5 * (lo + hi)


def check_confidence(p: float) -> float:
    """``p`` if it is a probability in (0, 1), else :class:`UserError` (``--confidence``)."""
    if not (isinstance(p, float) and math.isfinite(p) and 0.0 < p < 1.0):
        raise UserError(f"--confidence: {p!r} is not allowed; expected a probability "
                        "0 < P < 1 (e.g. 0.95)")
    return p


def radial_quantile(cov: NDArray, p: float) -> NDArray:
    """P-quantile of the radial error of a zero-mean 2-D Gaussian error.

    Parameters
    ----------
    cov : (..., 2, 2) float
        Horizontal covariance [m^2].
    p : float
        Probability, 0 < p < 1.

    Returns
    -------
    (...) float
        The radius [m] that holds the error with probability ``p`` (exact Hoyt quantile,
        linear interpolation in ``s2/s1`` on 201 points: relative error < 1e-4).
    """
    ev = np.linalg.eigvalsh(np.asarray(cov, dtype=float))        # ascending
    s1 = np.sqrt(np.maximum(ev[..., 1], 0.0))
    s2 = np.sqrt(np.maximum(ev[..., 0], 0.0))
    ratio = np.divide(s2, s1, out=np.zeros_like(s1), where=s1 > 0)
    rho, k = _k_table(float(p))
    return s1 * np.interp(ratio, rho, k)


# -- random terms -----------------------------------------------------------------------
@dataclass(frozen=True)
class RandomTerm:
    """One 1-sigma specification value of the IMU: a random constant or a noise term.

    Attributes
    ----------
    sensor : {"gyro", "accel"}
    key : str
        The ``imu.<sensor>.<key>`` key holding the 1-sigma value (its own unit).
    unit_label : str
    keep : tuple of str
        Keys copied with it (the correlation time of a Gauss-Markov term).
    """

    sensor: str
    key: str
    unit_label: str
    keep: tuple[str, ...] = ()

    @property
    def name(self) -> str:
        """The scenario key, ``imu.<sensor>.<key>``."""
        return f"imu.{self.sensor}.{self.key}"

    def value_of(self, imu: ImuConfig) -> float:
        """Its 1-sigma value in ``imu`` [key unit]."""
        return float(getattr(getattr(imu, self.sensor), self.key))

    def alone(self, imu: ImuConfig, value: float | None = None) -> ImuConfig:
        """An IMU with only this term (at ``value``, default the value in ``imu``)."""
        part = GyroConfig() if self.sensor == "gyro" else AccelConfig()
        src = getattr(imu, self.sensor)
        kw = {k: getattr(src, k) for k in self.keep}
        kw[self.key] = self.value_of(imu) if value is None else float(value)
        return ImuConfig(rate_hz=imu.rate_hz, seed=imu.seed,
                         **{self.sensor: replace(part, **kw)})


_LABELS = {"bias_sigma_deg_h": "deg/h", "scale_factor_sigma_ppm": "ppm",
           "misalignment_sigma_arcsec": "arcsec", "bias_sigma_ug": "ug",
           "arw_deg_rth": "deg/sqrt(h)", "bias_instability_deg_h": "deg/h",
           "rrw_deg_h_rth": "deg/h/sqrt(h)", "vrw_ug_rthz": "ug/sqrt(Hz)",
           "bias_instability_ug": "ug"}

#: Every random specification value the covariance tracker propagates: the 1-sigma
#: random constants (``rins_imu_sim.model.CONSTANT_TERMS``) and the noise terms but
#: output quantization (not modelled by the tracker; a bounded error).
RANDOM_TERMS: tuple[RandomTerm, ...] = tuple(
    [RandomTerm(sec, sk, _LABELS[sk]) for sec, _k, sk, _n in CONSTANT_TERMS]
    + [RandomTerm(t.sensor, t.key, _LABELS[t.key], (t.tau_key,) if t.tau_key else ())
       for t in NOISE_TERMS if t.process != QUANTIZATION])


def without_random(imu: ImuConfig) -> ImuConfig:
    """``imu`` with every random term (:data:`RANDOM_TERMS`) and quantization off."""
    parts: dict[str, dict[str, float]] = {"gyro": {}, "accel": {}}
    for rt in RANDOM_TERMS:
        parts[rt.sensor][rt.key] = 0.0
    for t in NOISE_TERMS:
        parts[t.sensor][t.key] = 0.0
    return replace(imu, gyro=replace(imu.gyro, **parts["gyro"]),
                   accel=replace(imu.accel, **parts["accel"]))


# -- the budget -------------------------------------------------------------------------
@dataclass
class Budget:
    """Every term's contribution on a common time grid, at the scenario's values.

    Attributes
    ----------
    t_s : (G,) float
        Grid times [s], from 0 every ``grid_s``.
    det_terms : tuple of Term
        The Cd deterministic terms with a non-zero value.
    det_values : (Cd,) float
        Their values [key unit].
    det_per_unit_peak_m, det_per_unit_final_m : (Cd,) float
        Peak and final radial error per unit of each term [m / unit].
    det_ne_m : (G, Cd, 2) float
        North, east error of each term at its value [m].
    combined_ne_m : (G, 2) float
        The linear model with every deterministic term together [m].
    combined_peak_1s_m : float
        Peak radial of the combined error on the model's 1 s grid [m].
    rand_terms : tuple of RandomTerm
        The Cr random terms with a non-zero value.
    rand_values : (Cr,) float
    rand_cov_m2 : (G, Cr, 2, 2) float
        Horizontal (E, N) covariance of each term alone [m^2].
    """

    t_s: NDArray
    det_terms: tuple[Term, ...]
    det_values: NDArray
    det_per_unit_peak_m: NDArray
    det_per_unit_final_m: NDArray
    det_ne_m: NDArray
    combined_ne_m: NDArray
    combined_peak_1s_m: float
    rand_terms: tuple[RandomTerm, ...]
    rand_values: NDArray
    rand_cov_m2: NDArray

    @property
    def other_ne_m(self) -> NDArray:
        """(G, 2) the combined error minus the sum of the catalogue's terms [m]: the
        terms outside the catalogue (temperature, lever arm, initial errors)."""
        return self.combined_ne_m - self.det_ne_m.sum(axis=1)


def select(imu: ImuConfig, names=None) -> tuple[list[Term], list[RandomTerm]]:
    """The scenario's non-zero deterministic and random terms (all, or those named;
    an unknown name is a :class:`UserError` naming the allowed ones)."""
    det = [t for t in TERMS if t.value_of(imu) != 0.0]
    rnd = [r for r in RANDOM_TERMS if r.value_of(imu) != 0.0]
    if names is None:
        return det, rnd
    allowed = [t.name for t in det] + [r.name for r in rnd]
    bad = [n for n in names if n not in allowed]
    if bad:
        raise UserError(f"--terms: {bad[0]!r} is not a term of this scenario's error set; "
                        "allowed: " + ", ".join(allowed))
    return [t for t in det if t.name in names], [r for r in rnd if r.name in names]


def compute_budget(scenario, duration_s: float, grid_s: float = 60.0,
                   names=None) -> Budget:
    """The budget of ``scenario`` (a validated :class:`rins_tools.scenario.Scenario`,
    used through ``site``, ``turntable``, ``imu``, ``ins``) over ``duration_s`` [s]."""
    from .covariance import CovarianceTracker
    from .runner import run_linear_model

    imu, site, sched = scenario.imu, scenario.site, scenario.turntable.schedule()
    det, rnd = select(imu, names)
    if not det and not rnd:
        raise UserError("--scenario: its error set is empty (every IMU error term is 0); "
                        "allowed: a scenario with sensor errors (e.g. navgrade)")
    every = max(1, int(round(grid_s)))
    r = unit_responses(sched, site, det or [TERMS[0]], duration_s, rate_hz=imu.rate_hz,
                       vertical=scenario.ins.vertical, history_every_s=every)
    if not det:     # the responses of a placeholder column, dropped
        r = replace(r, terms=(), north_m=r.north_m[:, :0], east_m=r.east_m[:, :0],
                    peak_radial_m=r.peak_radial_m[:, :0], final_north_m=r.final_north_m[:, :0],
                    final_east_m=r.final_east_m[:, :0])
    vals = np.array([t.value_of(imu) for t in det])
    scale = vals / np.array([t.unit for t in det]) if det else np.zeros(0)
    det_ne = np.stack([r.north_m, r.east_m], axis=-1) * scale[None, :, None]
    lin = run_linear_model(SimpleNamespace(site=site, turntable=scenario.turntable, ins=scenario.ins,
                                           imu=without_random(imu), duration_s=duration_s),
                           duration_s)
    g = len(r.t_s)
    comb = np.stack([lin.north_m, lin.east_m], axis=-1)[::every][:g]
    t_ns = (np.round(r.t_s * 1e9)).astype(np.int64)
    covs = np.zeros((g, len(rnd), 2, 2))
    for j, rt in enumerate(rnd):
        tr = CovarianceTracker(sched, site, rt.alone(imu), scenario.ins.vertical)
        c = tr.position_covariances_enu(t_ns)
        covs[:, j] = c[:, :2, :2]
    return Budget(t_s=r.t_s, det_terms=tuple(det), det_values=vals,
                  det_per_unit_peak_m=r.peak_radial_m[0],
                  det_per_unit_final_m=np.hypot(r.final_north_m[0], r.final_east_m[0]),
                  det_ne_m=det_ne, combined_ne_m=comb,
                  combined_peak_1s_m=float(np.max(lin.radial_m)),
                  rand_terms=tuple(rnd), rand_values=np.array([x.value_of(imu) for x in rnd]),
                  rand_cov_m2=covs)


@dataclass(frozen=True)
class Contributions:
    """Per-term radial contributions at the end and at the peak [m] (``rand_*``: the
    P-quantile of each random term alone), and the totals' series (G,) [m]."""

    det_final_m: NDArray
    det_peak_m: NDArray
    rand_final_m: NDArray
    rand_peak_m: NDArray
    deterministic_m: NDArray
    random_m: NDArray
    total_m: NDArray


def contributions(b: Budget, p: float) -> Contributions:
    """Contributions of every term of ``b`` and the totals at confidence ``p``."""
    det_rad = np.hypot(b.det_ne_m[..., 0], b.det_ne_m[..., 1])           # (G, Cd)
    q = radial_quantile(b.rand_cov_m2, p) if b.rand_terms else np.zeros((len(b.t_s), 0))
    det_tot = np.hypot(b.combined_ne_m[:, 0], b.combined_ne_m[:, 1])
    rnd_tot = radial_quantile(b.rand_cov_m2.sum(axis=1), p)
    return Contributions(det_final_m=det_rad[-1], det_peak_m=det_rad.max(axis=0),
                         rand_final_m=q[-1], rand_peak_m=q.max(axis=0),
                         deterministic_m=det_tot, random_m=rnd_tot,
                         total_m=det_tot + rnd_tot)


def bound_series(b: Budget, det_scale: NDArray, rand_scale: NDArray, p: float) -> NDArray:
    """(G,) the bound the allocation meets [m]: ``|other| + sum_i a_i |d_i| +
    q_P(sum_j a_j^2 P_j)``, each deterministic term at its worst sign.

    Parameters
    ----------
    det_scale : (Cd,) float
        Factor ``a_i`` on each deterministic value.
    rand_scale : (Cr,) float
        Factor ``a_j`` on each 1-sigma value.
    """
    other = np.hypot(b.other_ne_m[:, 0], b.other_ne_m[:, 1])
    det = np.hypot(b.det_ne_m[..., 0], b.det_ne_m[..., 1]) @ np.asarray(det_scale)
    cov = np.einsum("gjab,j->gab", b.rand_cov_m2, np.asarray(rand_scale) ** 2)
    return other + det + radial_quantile(cov, p)


@dataclass(frozen=True)
class Allocation:
    """Scale factors on today's values that meet the target, and the values."""

    mode: str
    det_scale: NDArray
    rand_scale: NDArray
    det_values: NDArray
    rand_values: NDArray
    bound_peak_m: float


#: Largest factor the allocation puts on a value: the linear model drops products of two
#: coefficients, which a term loosened a hundredfold would no longer make negligible.
MAX_SCALE: float = 100.0


def allocate(b: Budget, target_m: float, p: float, mode: str,
             max_scale: float = MAX_SCALE) -> Allocation:
    """The specification that meets ``target_m`` [m] at confidence ``p`` by the bound.

    ``mode``: ``"equal"`` (every term the same peak contribution) or ``"proportional"``
    (every value scaled by one factor: shares proportional to today's contributions).
    Either is a factor ``c`` on a fixed direction (each factor capped at ``max_scale``),
    solved for ``max_t bound_series = target (1 - GRID_MARGIN)`` (the bound increases with
    ``c``); :class:`UserError` when the terms outside the catalogue alone exceed it.
    """
    c0 = contributions(b, p)
    if mode == "equal":
        d_dir = 1.0 / np.where(c0.det_peak_m > 0, c0.det_peak_m, np.inf)
        r_dir = 1.0 / np.where(c0.rand_peak_m > 0, c0.rand_peak_m, np.inf)
    elif mode == "proportional":
        d_dir, r_dir = np.ones(len(b.det_terms)), np.ones(len(b.rand_terms))
    else:
        raise ValueError(f"allocation mode {mode!r}")
    goal = target_m * (1.0 - GRID_MARGIN)
    other = float(np.hypot(b.other_ne_m[:, 0], b.other_ne_m[:, 1]).max())
    if other >= goal:
        raise UserError(f"--target: {target_m:g} m cannot be met: the terms outside the "
                        f"catalogue (temperature, lever arm, initial errors) alone reach "
                        f"{other:.4g} m; allowed: a target above that")

    def excess(logc: float) -> float:
        c = math.exp(logc)
        return float(bound_series(b, np.minimum(c * d_dir, max_scale),
                                  np.minimum(c * r_dir, max_scale), p).max()) - goal

    dirs = np.concatenate([d_dir, r_dir])
    if not np.any(dirs > 0):
        raise UserError("--target: the scenario has no term to allocate (every one is zero)")
    hi = math.log(max_scale / dirs[dirs > 0].min())
    if excess(hi) <= 0:
        logc = hi
    else:
        logc = scipy.optimize.brentq(excess, -60.0, hi, xtol=1e-10)
    c = math.exp(logc)
    ds, rs = np.minimum(c * d_dir, max_scale), np.minimum(c * r_dir, max_scale)
    return Allocation(mode, ds, rs, ds * b.det_values, rs * b.rand_values,
                      float(bound_series(b, ds, rs, p).max()))


__all__ = ["GRID_MARGIN", "radial_quantile", "check_confidence", "RandomTerm", "RANDOM_TERMS",
           "without_random", "Budget", "select", "compute_budget", "Contributions",
           "contributions", "bound_series", "Allocation", "MAX_SCALE", "allocate"]
