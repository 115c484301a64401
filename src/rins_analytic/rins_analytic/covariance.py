"""Covariance of the INS error from a sensor specification (ROS-free).

:class:`CovarianceTracker` propagates the 1-sigma values of a scenario (its ``imu``
section: random-constant sigmas and the noise terms of
:data:`rins_imu_sim.config.NOISE_TERMS`) through the linear error model of
:mod:`rins_analytic.dynamics`, online (one stamp at a time, the emulated INS's fix
covariance) or in bulk (the batch engine, ``./rins analyze``). What is exact and what
is approximated is listed in the class docstring and in ``docs/analytic.md``.
"""
from __future__ import annotations

from dataclasses import replace
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rins_common.config import MISALIGNMENT_KEYS
from rins_common.conventions import (
    COVARIANCE_TYPE_APPROXIMATED,
    COVARIANCE_TYPE_DIAGONAL_KNOWN,
    COVARIANCE_TYPE_UNKNOWN,
    VERTICAL_HOLD,
)
from rins_common.site import Site
from rins_common.timing import sample_counts
from rins_imu_sim.config import (
    GAUSS_MARKOV,
    NOISE_TERMS,
    QUANTIZATION,
    RANDOM_WALK,
    WHITE,
    AccelConfig,
    GyroConfig,
    ImuConfig,
)
from rins_imu_sim.model import CONSTANT_TERMS
from rins_turntable.config import TurntableConfig

from .dynamics import LinearErrorModel, ModalPropagator, enu_from_position_states, van_loan_noise
from .inputs import NavErrorInputs, TruthSamples, samples_per_step

#: Columns of the model input ``u = (eps_n, nabla_n)`` that each sensor's errors enter.
_INPUT_COLUMNS = {"gyro": slice(0, 3), "accel": slice(3, 6)}


def _unit_configs(imu: ImuConfig) -> list[tuple[str, float, ImuConfig]]:
    """``(label, sigma [key unit], unit config)`` for each random constant with a sigma.

    The unit config has that one term at 1 (in its key's unit) and every other term
    zero, so the linear model driven by it is the sensitivity of the position error
    to the constant (the error model is linear in each of these constants).
    """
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


class NoiseSystem(NamedTuple):
    """The active error states augmented with the states of the coloured noise terms:
    ``x' = F x + w``, ``E[w w'] = Qc delta``, initial covariance ``P0``."""

    F: NDArray
    Qc: NDArray
    P0: NDArray
    #: What is not propagated exactly (empty: every term is).
    approximations: list[str]


def noise_system(imu: ImuConfig, Fa: NDArray, Ga: NDArray, rotating: bool) -> NoiseSystem:
    """Augmented linear system of the noise terms of ``imu`` (:data:`NOISE_TERMS`).

    White noise enters through ``Ga`` with the spectral density ``size^2 I`` (isotropic
    noise stays isotropic in ENU whatever the gimbal does); each Gauss-Markov bias or
    random walk adds three ENU-frame states (exact only when ``rotating`` is False);
    quantization is not modelled.

    Parameters
    ----------
    imu : ImuConfig
    Fa, Ga : (na, na), (na, 6) ndarray
        The error model on its active states (:attr:`LinearErrorModel.F_active`, ...).
    rotating : bool
        The gimbal turns (the rotation of the coloured terms is then ignored).
    """
    na = Fa.shape[0]
    Qw = np.zeros((6, 6))
    blocks = []            # (input columns of Ga, F diagonal, PSD, initial variance)
    approximations: list[str] = []
    quantized = False
    for term in NOISE_TERMS:
        size = term.si(imu)
        if size <= 0.0:
            continue
        cols = _INPUT_COLUMNS[term.sensor]
        if term.process == WHITE:
            Qw[cols, cols] = size ** 2 * np.eye(3)
        elif term.process == GAUSS_MARKOV:
            tau = term.tau_s(imu)
            blocks.append((cols, -1.0 / tau, 2 * size * size / tau, size * size))
            if rotating:
                approximations.append(f"{term.label} treated as an ENU-frame Gauss-Markov "
                                      "process (rotation ignored)")
        elif term.process == RANDOM_WALK:
            blocks.append((cols, 0.0, size ** 2, 0.0))
            if rotating:
                approximations.append(f"{term.label} treated as an ENU-frame random walk "
                                      "(rotation ignored)")
        elif term.process == QUANTIZATION:
            quantized = True
        else:
            raise ValueError(f"noise term {term.name}: unknown process {term.process!r}")
    if quantized:
        approximations.append("output quantization not modelled (bounded error)")
    n = na + 3 * len(blocks)
    F = np.zeros((n, n))
    F[:na, :na] = Fa
    Qc = np.zeros((n, n))
    Qc[:na, :na] = Ga @ Qw @ Ga.T
    P0 = np.zeros((n, n))
    for i, (cols_in, f, psd, var0) in enumerate(blocks):
        r = slice(na + 3 * i, na + 3 * i + 3)
        F[:na, r] = Ga[:, cols_in]
        F[r, r] = f * np.eye(3)
        Qc[r, r] = psd * np.eye(3)
        P0[r, r] = var0 * np.eye(3)
    return NoiseSystem(F, Qc, P0, approximations)


class CovarianceTracker:
    """Online covariance of the INS error from the scenario's 1-sigma values.

    What it propagates (all through the same linear model as :class:`LinearErrorModel`):

    * random constants (``imu.{gyro,accel}.{bias,scale_factor,misalignment}_sigma_*``):
      exactly, as ``x = S c`` with the sensitivity ``S`` of the state to each constant
      driven by the IMU error model with that constant at one unit, rotated by the
      schedule (:class:`rins_analytic.inputs.NavErrorInputs`), and
      ``cov(c) = diag(sigma^2)``;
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

    def __init__(self, schedule, site: Site, imu: ImuConfig, vertical: str = VERTICAL_HOLD,
                 step_s: float = 1.0):
        self.site = site
        self.rate_hz = float(imu.rate_hz)
        self.m = samples_per_step(self.rate_hz, step_s)
        self.h = self.m / self.rate_hz
        self._model = LinearErrorModel(site, self.h, vertical)
        self.active = self._model.active
        self._T = enu_from_position_states(site)
        # random constants: x = S c
        cols = _unit_configs(imu)
        self.constants = [c[0] for c in cols]
        self._sigma2 = np.array([c[1] for c in cols]) ** 2
        shared = TruthSamples(schedule, site, self.rate_hz)
        self._inputs = [NavErrorInputs(schedule, site, c[2], self.m, shared) for c in cols]
        self._S = np.zeros((len(self.active), len(cols)))
        # noise processes: augmented, time-invariant
        noise = noise_system(imu, self._model.F_active, self._model.G_active,
                             rotating=schedule.cycle_ns != 0)
        self.approximations: list[str] = noise.approximations
        self._Fn, self._Qcn = noise.F, noise.Qc
        self._noise = bool(np.any(noise.Qc) or np.any(noise.P0))
        self._phi_n, self._qd_n = van_loan_noise(noise.F, noise.Qc, self.h)
        self._P = noise.P0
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
            prop = ModalPropagator(self._model.F_active, self._model.G_active, hr)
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
        """The INS node's covariance source (``rins_ins.node.CovarianceSource``):
        ``(cov_enu_m2 (3, 3), covariance_type)`` at ``t_ns``, or None when the scenario
        has no stochastic term."""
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


__all__ = ["CovarianceTracker", "NoiseSystem", "noise_system"]
