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

from rins_common import earth
from rins_common.config import MISALIGNMENT_KEYS
from rins_common.conventions import (
    COVARIANCE_TYPE_APPROXIMATED,
    COVARIANCE_TYPE_DIAGONAL_KNOWN,
    COVARIANCE_TYPE_UNKNOWN,
    VERTICAL_HOLD,
)
from rins_common.rotation import quat_to_dcm
from rins_common.site import Site
from rins_common.timing import sample_counts, sample_index, stamps_of
from rins_common.units import NS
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
from rins_imu_sim.model import CONSTANT_TERMS, ImuModel
from rins_kinematics.vehicle import Vehicle, VehicleConfig
from rins_turntable.config import TurntableConfig

from .block_noise import (
    INPUT_COLUMNS,
    ColouredTerm,
    augmented_steps,
    block_attitudes,
    coloured_terms,
    period_steps,
    propagate,
)
from .dynamics import (
    I_DH,
    I_DLAT,
    I_DLON,
    LinearErrorModel,
    ModalPropagator,
    enu_from_position_states,
    van_loan_noise,
)
from .inputs import NavErrorInputs, TruthSamples, linear_unit_inputs, samples_per_step
from .moving import MovingErrorModel, noise_steps, recursion, step_length_s
from .runner import POLE_MARGIN_DEG, moving_vehicle, nears_pole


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
    """The noise terms of a scenario as the tracker propagates them."""

    #: Spectral density (na, na) of the white terms (ARW, VRW) on the active states.
    Qc: NDArray
    #: The Gauss-Markov and random-walk terms, carried in block axes.
    coloured: list[ColouredTerm]
    #: What is not propagated exactly (empty: every term is).
    approximations: list[str]


def noise_system(imu: ImuConfig, Ga: NDArray) -> NoiseSystem:
    """The noise terms of ``imu`` (:data:`NOISE_TERMS`) for the tracker.

    White noise enters through ``Ga`` with the spectral density ``size^2 I``: isotropic
    per-sample noise stays isotropic whatever ``C(t)`` is (``C N C' = N`` for
    ``N = size^2 I``), so this is exact under any rotation. Gauss-Markov biases and the
    rate random walk are block-frame states driven through ``C(t)``
    (:mod:`rins_analytic.block_noise`), exact too. Quantization is not modelled.

    Parameters
    ----------
    imu : ImuConfig
    Ga : (na, 6) ndarray
        Input matrix on the active states (:attr:`LinearErrorModel.G_active`).
    """
    Qw = np.zeros((6, 6))
    approximations: list[str] = []
    for term in NOISE_TERMS:
        size = term.si(imu)
        if size <= 0.0:
            continue
        cols = INPUT_COLUMNS[term.sensor]
        if term.process == WHITE:
            Qw[cols, cols] = size ** 2 * np.eye(3)
        elif term.process == QUANTIZATION:
            if not approximations:
                approximations.append("output quantization not modelled (bounded error)")
        elif term.process not in (GAUSS_MARKOV, RANDOM_WALK):
            raise ValueError(f"noise term {term.name}: unknown process {term.process!r}")
    return NoiseSystem(Ga @ Qw @ Ga.T, coloured_terms(imu), approximations)


#: Grid steps computed at once for the published covariance with ``on_grid`` (1 min at
#: the default 1 s step: about 15 ms of CPU on a ship, so a stamp costs an index).
GRID_LOOKAHEAD: int = 60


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
    * bias instability (first-order Gauss-Markov, gyro and accelerometer) and rate
      random walk: exactly, as states in the IMU block's axes (where they live), driven
      into the error through the block attitude ``C(t)`` sample by sample, as the
      simulator draws them (:mod:`rins_analytic.block_noise`); under a rotation
      sequence the modulation removes most of their low-frequency power, which this
      captures;
    * output quantization: not modelled (the remainder is carried, so the angle and
      velocity errors it causes stay bounded by half a pulse).

    :attr:`covariance_type` is ``COVARIANCE_TYPE_DIAGONAL_KNOWN`` (2) when everything
    in the scenario is propagated exactly, ``COVARIANCE_TYPE_APPROXIMATED`` (1)
    otherwise (the full 3x3 matrix is filled in both cases); :attr:`approximations`
    says why.

    On a moving vehicle the published covariance (:meth:`__call__`, what the INS puts on
    its fixes) is that of the last grid step ``<= t`` (``on_grid``): a step in between
    would need the sensitivities of every constant and the vehicle's dynamics over a
    partial step per stamp (ms each), and a covariance changes over 1 s by less
    than 1e-3 of itself after the first minute. The steps are computed
    :data:`GRID_LOOKAHEAD` at a time and kept, so a stamp costs an index.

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
    vehicle : rins_kinematics.vehicle.Vehicle, optional
        A moving vehicle: the same moving-base dynamics as the linear model
        (:class:`rins_analytic.moving.MovingErrorModel`, one ``Phi_k``, ``Gamma_k``,
        ``Qd_k`` per grid step) and the block attitude ``rot_n_vehicle(t)
        rot_vehicle_imu(t)``; None: the static vehicle at the site (today's tracker). A
        track that comes within :data:`rins_analytic.runner.POLE_MARGIN_DEG` of a pole
        within ``duration_s`` keeps the static vehicle (an :attr:`approximations` entry).
    on_grid : bool, optional
        Publish the covariance of the last grid step ``<= t`` (class doc); default True on
        a moving vehicle, False on the static one (exact at every stamp).
    duration_s : float
        The span over which the track is checked against the poles [s].

    Examples
    --------
    >>> tracker = CovarianceTracker.from_scenario(scenario)
    >>> cov_enu = tracker.position_covariance_enu(t_ns)   # (3, 3) m^2, E N U
    """

    def __init__(self, schedule, site: Site, imu: ImuConfig, vertical: str = VERTICAL_HOLD,
                 step_s: float = 1.0, vehicle=None, on_grid: bool | None = None,
                 duration_s: float = 86400.0):
        pole = vehicle is not None and nears_pole(vehicle, np.array([0, round(duration_s * NS)]))
        if pole:
            vehicle = None
        self.on_grid = vehicle is not None if on_grid is None else bool(on_grid)
        self._grid_cache: tuple[int, NDArray] | None = None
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
        self._vehicle = vehicle
        self._moving = None if vehicle is None else \
            MovingErrorModel(vehicle, self.rate_hz, self.m, vertical)
        shared = TruthSamples(schedule, site, self.rate_hz, vehicle=vehicle)
        self._shared = shared
        self._inputs = [NavErrorInputs(schedule, site, c[2], self.m, shared) for c in cols]
        # on a moving vehicle nothing repeats: the unit constants' inputs in their linear
        # form, all from one truth per block (:func:`rins_analytic.inputs.linear_unit_inputs`)
        self._unit_A = None if vehicle is None or not cols else np.array(
            [ImuModel(c[2]).linear_error_matrices() for c in cols])
        self._S = np.zeros((len(self.active), len(cols)))
        self._input_period = None if vehicle is not None else \
            period_steps(schedule, self.rate_hz, self.m)
        self._u_period: NDArray | None = None
        # noise: the active states augmented with the block-frame coloured states
        noise = noise_system(imu, self._model.G_active)
        self.approximations: list[str] = list(noise.approximations)
        if pole:
            self.approximations.append(
                f"the track comes within {POLE_MARGIN_DEG:g} deg of a pole, where the moving-base "
                "model's ENU form is singular: the static vehicle at the site")
        self._schedule = schedule
        self._Qc, self._terms = noise.Qc, noise.coloured
        self._noise = bool(np.any(noise.Qc)) or bool(self._terms)
        na = len(self.active)
        self._P = np.zeros((na + 3 * len(self._terms),) * 2)
        for i, term in enumerate(self._terms):
            r = slice(na + 3 * i, na + 3 * i + 3)
            self._P[r, r] = term.var0 * np.eye(3)
        self._qd_x = van_loan_noise(self._model.F_active, self._Qc, self.h)[1]
        self._period = period_steps(schedule, self.rate_hz, self.m) if self._terms else 1
        if vehicle is not None:
            self._period = None         # the vehicle's motion does not repeat
        self._table: tuple[NDArray, NDArray] | None = None
        self._j = 0
        self._j_start = 0               # the step navigation starts at (seed)
        self._partial: dict[int, tuple] = {}

    @classmethod
    def from_scenario(cls, scenario, step_s: float = 1.0, moving_base: bool = False
                      ) -> CovarianceTracker:
        """Tracker for a validated :class:`rins_tools.scenario.Scenario`.

        ``moving_base``: on a moving vehicle (``vehicle.motion`` moored or transit), the
        moving-base dynamics (``./rins analyze``); False (default): the static vehicle at
        the site, what the INS publishes today in both paths (the emulated INS builds its
        tracker with :meth:`from_sections` without ``vehicle``; the batch engine's bag
        with this method; they must agree, see docs/analytic.md).
        """
        return cls(scenario.turntable.joint_schedule(), scenario.site, scenario.imu,
                   scenario.ins.vertical, step_s,
                   moving_vehicle(scenario) if moving_base else None,
                   duration_s=float(scenario.duration_s))

    @classmethod
    def from_sections(cls, site: dict | None, turntable: dict | None, imu: dict | None,
                      vertical: str = VERTICAL_HOLD, step_s: float = 1.0,
                      vehicle: dict | None = None, duration_s: float = 86400.0
                      ) -> CovarianceTracker:
        """Tracker from the ``site``, ``turntable``, ``imu`` (and ``vehicle``) mappings of a
        scenario (e.g. the YAML latched on ``/rins/scenario``), validated by their packages.
        Without ``vehicle`` (or with ``motion: static``) the vehicle is the static one;
        with a moving ``vehicle`` mapping, the moving-base dynamics.

        Use the scenario's ``imu`` section, with its sigmas: the effective values
        published on ``/rins/imu/error_model`` have the random constants drawn (their
        sigmas 0), which an INS does not know.
        """
        tt = TurntableConfig.from_dict(turntable)
        st = Site.from_dict(site)
        vc = VehicleConfig.from_dict(vehicle)
        return cls(tt.joint_schedule(), st, ImuConfig.from_dict(imu), vertical, step_s,
                   Vehicle(vc, st) if vc.moving else None, duration_s=duration_s)

    @property
    def coloured(self) -> tuple:
        """The coloured terms carried as block-frame states (their order in the state)."""
        return tuple(self._terms)

    def seed(self, P0: ArrayLike, start_ns: int = 0, S0: ArrayLike | None = None,
             X0: ArrayLike | None = None) -> None:
        """Start from the error-state covariance ``P0`` (9, 9) (:data:`STATE_NAMES` order,
        phi of eq. (2) and dv in ENU) instead of zero, at ``start_ns``, with the part of the
        state driven by the random constants ``S0`` (9, nc) (the sensitivities at the start,
        columns in :attr:`constants` order; the state is ``S c`` plus the rest of
        covariance ``P``), and the covariance ``X0`` (9, 3 n) of the state with the
        coloured terms' block-frame states (:attr:`coloured` order): a self-alignment's
        residual at its end, when the INS starts navigating (``rins_tools.alignment_seed``).

        The propagation then starts at the grid step nearest ``start_ns`` (exact when the
        alignment lasts whole seconds); the sensor errors act from there on, at their
        absolute times (the gimbal's phase, the vehicle's state); a query before it gets
        the seed (the INS is aligning at its known position: no position error). Starting
        at t = 0 instead would run the alignment's tilt a Schuler phase of 10 min ahead
        (at 1 h its position error is ``sin`` of 50 min's phase, not 60 min's: 45 % less).
        Call before the first query; the held states' rows are ignored."""
        if self._j != self._j_start or self._grid_cache is not None:
            raise ValueError("seed() must come before the first propagation")
        na = len(self.active)
        self._P[:na, :na] += np.asarray(P0, dtype=float)[np.ix_(self.active, self.active)]
        self._noise = True              # the seeded covariance propagates even without noise
        if S0 is not None:
            S0 = np.asarray(S0, dtype=float)
            if S0.shape != (9, len(self.constants)):
                raise ValueError(f"S0 must be (9, {len(self.constants)}), got {S0.shape}")
            self._S = S0[self.active].copy()
        if X0 is not None:
            X0 = np.asarray(X0, dtype=float)
            if X0.shape != (9, 3 * len(self._terms)):
                raise ValueError(f"X0 must be (9, {3 * len(self._terms)}), got {X0.shape}")
            self._P[:na, na:] = X0[self.active]
            self._P[na:, :na] = X0[self.active].T
        k = max(sample_index(self.rate_hz, int(start_ns)), 0)
        self._j_start = self._j = int(round(k / self.m))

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
        """Summed inputs (K, 6, nc) of the unit constants over grid steps ``j0 .. j1-1``.

        The unit configs have no temperature term, so their inputs repeat with the block
        attitudes: one period is stacked once and indexed (what each input's own cache
        would return, without 24 calls per step).
        """
        if not self._inputs:
            return np.zeros((j1 - j0, 6, 0))
        if self._input_period is None:
            # block by block, every unit input per block: they share one TruthSamples,
            # which keeps the last block's truth (the vehicle's state, the truth
            # increments), so it is computed once per block, not once per input
            out = np.empty((j1 - j0, 6, len(self._inputs)))
            for a in range(j0, j1, NavErrorInputs.BLOCK_STEPS):
                b = min(j1, a + NavErrorInputs.BLOCK_STEPS)
                for c, src in enumerate(self._inputs):
                    out[a - j0:b - j0, :, c] = src.steps(a, b)
            return out
        if self._u_period is None:
            p = self._input_period
            self._u_period = np.stack([src.steps(0, p) for src in self._inputs], axis=-1)
        return self._u_period[np.arange(j0, j1) % self._input_period]

    def _run_constants(self, u: NDArray, mv: tuple | None = None) -> NDArray:
        """Sensitivities (K, na, nc) after each of K steps of mean input ``u`` (K, 6, nc):
        the modal propagator over chunks, the plain recursion for a few steps (the
        online path: ``lfilter`` per mode costs more than the matrix products there);
        on a moving vehicle the per-step ``(Phi, Gamma)`` of ``mv``."""
        if mv is not None:
            return recursion(mv[0], np.matmul(mv[1], u), self._S)
        prop = self._model.propagator(self.h)
        if len(u) > 4:
            return prop.run(u, self._S)
        out = np.empty((len(u),) + self._S.shape)
        S = self._S
        for k in range(len(u)):
            S = prop.phi @ S + prop.gamma @ u[k]
            out[k] = S
        return out

    def _steps(self, C: NDArray, prop: ModalPropagator, h: float, qd_x: NDArray
               ) -> tuple[NDArray, NDArray]:
        """Augmented ``(Phi, Qd)`` (K, n, n) of steps with block attitudes C (K, m, 3, 3)."""
        return augmented_steps(self._terms, C, 1.0 / self.rate_hz, prop.phi, prop.gamma, h,
                               qd_x)

    def _moving_steps(self, k0: int, k1: int) -> tuple[NDArray, NDArray, NDArray]:
        """``(Phi, Gamma, Qd_x)`` (K, ...) of the moving vehicle's grid steps over samples
        ``k0 .. k1`` (whole steps of ``m`` samples, or one partial step)."""
        ks = np.arange(k0, k1 + 1, self.m) if k1 - k0 >= self.m else np.array([k0, k1])
        t = stamps_of(self.rate_hz, ks)
        Phi, Gam, Fa = self._moving.discrete(t)
        return Phi, Gam, noise_steps(Fa, self._Qc, step_length_s(t))

    def _moving_inputs(self, k0: int, k1: int) -> tuple[NDArray, NDArray]:
        """On a moving vehicle: the unit constants' summed inputs (K, 6, nc) of the grid
        steps over samples ``k0 .. k1`` (whole steps of ``m`` samples, or one partial step)
        and the block attitudes ``rot_n_imu`` (k1 - k0, 3, 3) at the samples' middles, both
        from one truth per block (the same attitudes :func:`block_noise.block_attitudes`
        gives: ``rot_n_vehicle rot_vehicle_imu`` at the same instants)."""
        per = self.m if k1 - k0 >= self.m else k1 - k0
        nc = 0 if self._unit_A is None else len(self._unit_A)
        us, Cs = [], []
        block = NavErrorInputs.BLOCK_STEPS * per
        for a in range(k0, k1, block):
            b = min(k1, a + block)
            t, dth, dv, q = self._shared.get(a, b)
            C = quat_to_dcm(q)
            Cs.append(C)
            us.append(np.zeros(((b - a) // per, 6, 0)) if not nc else
                      linear_unit_inputs(C, np.diff(t) / NS, dth, dv, self._unit_A, per))
        return np.concatenate(us), np.concatenate(Cs)

    def _tables(self, j0: int, j1: int, mv: tuple | None = None, C: NDArray | None = None
                ) -> tuple[NDArray, NDArray, NDArray]:
        """``(Phi, Qd, idx)``: the augmented transition of grid step ``j0 + k`` is
        ``Phi[idx[k]]`` (one table per period of the block attitudes, when there is one;
        on a moving vehicle one per step, from ``mv`` and the block attitudes ``C`` of
        :meth:`_moving_inputs`)."""
        m = self.m
        if mv is not None:
            Phi, Qd = augmented_steps(self._terms, C.reshape(j1 - j0, m, 3, 3),
                                      1.0 / self.rate_hz, mv[0], mv[1], self.h, mv[2])
            return Phi, Qd, np.arange(j1 - j0)
        prop = self._model.propagator(self.h)
        if self._period is None:
            C = block_attitudes(self._schedule, self.site, self.rate_hz, j0 * m, j1 * m)
            Phi, Qd = self._steps(C.reshape(j1 - j0, m, 3, 3), prop, self.h, self._qd_x)
            return Phi, Qd, np.arange(j1 - j0)
        if self._table is None:
            p = self._period
            C = block_attitudes(self._schedule, self.site, self.rate_hz, 0, p * m)
            self._table = self._steps(C.reshape(p, m, 3, 3), prop, self.h, self._qd_x)
        return (*self._table, np.arange(j0, j1) % self._period)

    def _advance(self, j1: int, want: NDArray | None = None) -> tuple[NDArray, NDArray]:
        """Advance the committed state to grid step ``j1``.

        Returns the sensitivities (W, na, nc) and the noise covariance of the active
        states (W, na, na) at the distinct, sorted steps ``want`` (within (j, j1]).
        """
        want = np.zeros(0, dtype=np.int64) if want is None else np.asarray(want)
        na, nc = len(self.active), len(self.constants)
        S_out = np.empty((len(want), na, nc))
        P_out = np.empty((len(want), na, na))
        chunk = 3600
        while self._j < j1:
            j0, jb = self._j, min(j1, self._j + chunk)
            sel = np.flatnonzero((want > j0) & (want <= jb))
            ks = want[sel] - j0 - 1                       # indices within the chunk
            mv = C = None
            if self._moving is not None:
                mv = self._moving_steps(j0 * self.m, jb * self.m)
                u, C = self._moving_inputs(j0 * self.m, jb * self.m)
            elif self._inputs:
                u = self._step_inputs(j0, jb)
            if self._inputs:
                S_hist = self._run_constants(u / self.h, mv)
                S_out[sel] = S_hist[ks]
                self._S = S_hist[-1]
            else:
                S_out[sel] = self._S
            if self._noise:
                Phi, Qd, idx = self._tables(j0, jb, mv, C)
                record = np.full(jb - j0, -1, dtype=np.int64)
                record[ks] = sel
                propagate(self._P, Phi, Qd, idx, record, na, P_out)
            else:
                P_out[sel] = self._P[:na, :na]
            self._j = jb
        return S_out, P_out

    def _partial_step(self, r: int) -> tuple[NDArray, NDArray]:
        """``(S, P)`` ``r`` samples past the committed grid step (not committed)."""
        if r not in self._partial:
            hr = r / self.rate_hz
            prop = ModalPropagator(self._model.F_active, self._model.G_active, hr)
            qd_x = van_loan_noise(self._model.F_active, self._Qc, hr)[1]
            self._partial[r] = (prop, qd_x, hr)
        prop, qd_x, hr = self._partial[r]
        k0 = self._j * self.m
        mv = None if self._moving is None else self._moving_steps(k0, k0 + r)
        S = self._S
        C = None
        if mv is not None:
            u, C = self._moving_inputs(k0, k0 + r)
        elif self._inputs:
            u = np.stack([src.partial(self._j, r) for src in self._inputs], axis=-1)
        if self._inputs:
            S = prop.run(u / hr, self._S)[0] if mv is None else \
                mv[0][0] @ self._S + mv[1][0] @ (u[0] / hr)
        P = self._P
        if self._noise:
            if C is None:
                C = block_attitudes(self._schedule, self.site, self.rate_hz, k0, k0 + r)
            if mv is None:
                Phi, Qd = self._steps(C[None], prop, hr, qd_x)
            else:
                Phi, Qd = augmented_steps(self._terms, C[None], 1.0 / self.rate_hz, mv[0][0],
                                          mv[1][0], hr, mv[2][0])
            P = Phi[0] @ self._P @ Phi[0].T + Qd[0]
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

    def _Ta(self, t_ns: ArrayLike) -> NDArray:
        """State -> ENU position error [m] on the active states: (3, na) for the static
        vehicle; on a moving one (W, 3, na) with the radii and latitude of the vehicle's
        true position at the last IMU stamps ``<= t_ns`` (as the linear model and the INS's
        errors convert)."""
        if self._vehicle is None:
            return self._T[:, self.active]
        k = np.maximum(sample_counts(self.rate_hz, np.atleast_1d(t_ns)), 0)
        st = self._vehicle.state(stamps_of(self.rate_hz, k))
        rm_h, rn_h = earth.principal_radii(st.lat_rad, st.height_m)
        T = np.zeros((len(k), 3, 9))
        T[:, 0, I_DLON] = rn_h * np.cos(st.lat_rad)
        T[:, 1, I_DLAT] = rm_h
        T[:, 2, I_DH] = 1.0
        return T[:, :, self.active]

    def _enu(self, cov_a: NDArray, t_ns: int | None = None) -> NDArray:
        Ta = self._Ta(t_ns)
        if Ta.ndim == 3:
            Ta = Ta[0]
        return np.matmul(np.matmul(Ta, cov_a), Ta.T)

    def _enu_composed(self, S: NDArray, P: NDArray, t_ns: NDArray | None = None) -> NDArray:
        """``_enu(_compose(S, P))`` for stacks (W, ...), projected first (3 rows, not na)."""
        Ta = self._Ta(t_ns)
        TS = np.matmul(Ta, S)                                        # (W, 3, nc)
        out = np.matmul(np.matmul(Ta, P), np.swapaxes(Ta, -1, -2))
        wTS = TS * self._sigma2
        for a in range(3):                  # 3x3 per row as flat products: no tiny matmuls
            for b in range(a, 3):
                v = np.einsum("wi,wi->w", wTS[:, a], TS[:, b])
                out[:, a, b] += v
                if b != a:
                    out[:, b, a] += v
        return out

    def _locate(self, t_ns: ArrayLike) -> tuple[NDArray, NDArray]:
        """Grid step and remainder (samples) of the last IMU stamp ``<= t_ns`` (the start
        step, remainder 0, before navigation starts: :meth:`seed`)."""
        k = np.maximum(sample_counts(self.rate_hz, np.atleast_1d(t_ns)), 0)
        j, r = np.divmod(k, self.m)
        early = j < self._j_start
        return np.where(early, self._j_start, j), np.where(early, 0, r)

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
        ``NavSatFix.position_covariance`` order, row-major); with ``on_grid`` at the last
        grid step ``<= t_ns`` (class doc)."""
        if self.on_grid:           # plain integers: a stamp costs an index (class doc)
            j = max(sample_index(self.rate_hz, int(t_ns)), 0) // self.m
            return self._grid_enu(max(j, self._j_start)).copy()
        return self._enu(self._at(t_ns), t_ns)

    def _grid_enu(self, j: int) -> NDArray:
        """ENU position covariance (3, 3) at grid step ``j`` from the kept steps, computed
        :data:`GRID_LOOKAHEAD` steps at a time (``on_grid``)."""
        cache = self._grid_cache
        if cache is not None and cache[0] <= j < cache[0] + len(cache[1]):
            return cache[1][j - cache[0]]
        if j < self._j:
            raise ValueError(f"grid step {j} is before the tracker's state (step {self._j}); "
                             "calls must not go back in time")
        j0 = self._j
        want = np.arange(j0 + 1, max(j, j0 + GRID_LOOKAHEAD) + 1, dtype=np.int64)
        S0, P0 = self._S[None], self._P[None, :len(self.active), :len(self.active)]
        S, P = self._advance(int(want[-1]), want)
        steps = np.concatenate([[j0], want])
        covs = self._enu_composed(np.concatenate([S0, S]), np.concatenate([P0, P]),
                                  stamps_of(self.rate_hz, steps * self.m)
                                  if self._vehicle is not None else None)
        self._grid_cache = (j0, covs)
        return covs[j - j0]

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
        if self.on_grid:
            for i, j in enumerate(js):
                out[i] = self._grid_enu(int(j))
            return out
        on_grid = rs == 0
        i = 0
        while i < len(t):
            if on_grid[i] and js[i] > self._j:
                # every on-grid time up to the next off-grid one, in one pass
                off = np.flatnonzero(~on_grid[i:])
                k = i + (int(off[0]) if len(off) else len(t) - i)
                want, back = np.unique(js[i:k], return_inverse=True)
                S, P = self._advance(int(want[-1]), want)
                tw = stamps_of(self.rate_hz, want * self.m) if self._vehicle is not None \
                    else None
                out[i:k] = self._enu_composed(S, P, tw)[back]
                i = k
            else:
                out[i] = self.position_covariance_enu(int(t[i]))
                i += 1
        return out


__all__ = ["CovarianceTracker", "GRID_LOOKAHEAD", "NoiseSystem", "noise_system"]
