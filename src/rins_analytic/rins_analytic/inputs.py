"""The linear model's input: the IMU emulator's own sensor errors, rotated into ENU (ROS-free).

The analytic model never re-implements the sensor errors: for every IMU sample it applies
the IMU engineer's :class:`rins_imu_sim.model.ImuModel` (noise off,
:func:`deterministic_config`) to the exact truth increments of
:class:`rins_kinematics.truth.Truth`, takes ``measured - true`` and rotates it into ENU
with ``rot_n_imu`` of the schedule at the sample's middle. Rotating a sample's increment
with the attitude at its middle is accurate to ``(rate dt)^2 / 24 = 2e-7`` relative at
12 deg/s and 100 Hz. A grid step (:func:`samples_per_step` whole samples) sums its
samples: the exact interval integral the discretisation of
:mod:`rins_analytic.dynamics` takes.

On a moving vehicle the truth is :class:`rins_kinematics.truth.VehicleTruth` and the
attitude ``rot_n_vehicle(t) rot_vehicle_imu(t)`` (the vehicle's from
:class:`rins_kinematics.vehicle.Vehicle`). With ``imu.lever_arm_m`` the accelerometers'
lever-arm specific force (the simulator's truth with and without the lever arm) is an
input too, with its first moments within each grid step (:meth:`NavErrorInputs._samples`).
So is the size effect (``imu.accel.position_{x,y,z}_m``: each accelerometer's own lever arm,
:mod:`rins_kinematics.size_effect`), per axis. With ``ins.lever_arm_compensation`` the INS
removes the lever-arm terms of the positions it knows (``ins.accel_position_*_m``); the
terms are linear in the position, so the input is then the exact lever-arm increment of the
*unknown part* ``p_i - p_hat_i`` (zero for an exact calibration): the compensation's own
residual (:mod:`rins_ins.lever_arm`, bounded, sub-millimetre) is not modelled.
"""
from __future__ import annotations

import copy

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rins_common import earth
from rins_common.rotation import dcm_to_quat, quat_conj, quat_mul, quat_rotate
from rins_common.site import Site
from rins_common.timing import sample_times_ns
from rins_common.units import NS
from rins_imu_sim.config import NOISE_TERMS, ImuConfig, without_noise
from rins_imu_sim.model import ImuModel, resolve_constants
from rins_kinematics.size_effect import accel_positions, size_effect_truth
from rins_kinematics.truth import VehicleTruth
from rins_kinematics.two_axis import truth_for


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


def samples_per_step(rate_hz: float, step_s: float) -> int:
    """Whole IMU samples in one grid step (at least one)."""
    return max(1, int(round(float(step_s) * float(rate_hz))))


def deterministic_config(imu: ImuConfig) -> ImuConfig:
    """The IMU configuration with its random constants drawn (as the simulation draws
    them from ``imu.seed``) and every noise term off
    (:data:`rins_imu_sim.config.NOISE_TERMS`: ARW, VRW, bias instability, rate random
    walk and output quantization). What remains is the deterministic part of every
    error term (bias, scale factor and asymmetry, quadratic, misalignment, dynamic
    misalignment, g-sensitivity, temperature terms)."""
    return without_noise(resolve_constants(imu))


def _time_invariant(imu: ImuConfig) -> bool:
    """True when no error term depends on time except through the motion: no noise
    and no temperature coefficient acting on a varying temperature."""
    if any(term.value(imu) for term in NOISE_TERMS):
        return False
    t = imu.temperature
    varies = t.warmup_rise_degc != 0.0 or t.daily_amplitude_degc != 0.0
    coeffs = (imu.gyro.bias_tc_deg_h_per_degc, imu.gyro.scale_factor_tc_ppm_per_degc,
              imu.accel.bias_tc_ug_per_degc, imu.accel.scale_factor_tc_ppm_per_degc)
    return not (varies and any(any(c) for c in coeffs))


class TruthSamples:
    """Exact truth increments and mid-sample attitudes of a block of IMU samples,
    the last block kept so that several error models (the covariance tracker's unit
    constants) measuring the same samples share one truth computation.

    Parameters
    ----------
    schedule, site : Schedule, Site
    rate_hz : float
    lever_arm_m : (3,) array_like
        ``imu.lever_arm_m`` [m, block axes]: the accelerometers feel the lever-arm terms
        of the turning gimbal (:class:`rins_kinematics.truth.Truth`'s own, centripetal,
        tangential, Coriolis and the velocity steps at rate jumps), which an INS
        navigating the rotation centre takes for specific force: an error input,
        :meth:`lever_dv`. Zero by default (the paper).
    vehicle : rins_kinematics.vehicle.Vehicle, optional
        A moving vehicle: the truth is :class:`rins_kinematics.truth.VehicleTruth` and
        the attitude ``rot_n_imu = rot_n_vehicle(t) rot_vehicle_imu(t)``; None: the
        static vehicle at the site (``site.rot_n_vehicle``).
    size_effect_m : (3, 3) array_like, optional
        ``imu.accel.position_{x,y,z}_m`` rows [m, block axes]: accelerometer ``i`` at
        ``lever_arm_m + size_effect_m[i]`` (:mod:`rins_kinematics.size_effect`).
    compensated_m : (3, 3) array_like, optional
        The positions the INS compensates (``ins.accel_position_*_m`` with
        ``ins.lever_arm_compensation``); the error input is then the lever-arm increment of
        the positions' difference (module doc). None: no compensation.
    frame : {"enu", "ecef"}
        The frame the attitude rotates into: ENU at the vehicle's position (the default)
        or, on a moving vehicle, ECEF (``rot_e_imu = C_e_n rot_n_imu``, smooth through the
        poles where ENU is not: :mod:`rins_analytic.ecef`).
    """

    def __init__(self, schedule, site: Site, rate_hz: float,
                 lever_arm_m: ArrayLike = (0.0, 0.0, 0.0), vehicle=None,
                 size_effect_m: ArrayLike | None = None, compensated_m: ArrayLike | None = None,
                 frame: str = "enu"):
        self.schedule = schedule
        self.site = site
        self.rate_hz = float(rate_hz)
        self.vehicle = vehicle
        if frame not in ("enu", "ecef") or (frame == "ecef" and vehicle is None):
            raise ValueError(f"frame must be 'enu', or 'ecef' with a vehicle, got {frame!r}")
        self.frame = frame
        self.lever_arm_m = np.array(lever_arm_m, dtype=float).reshape(3)
        se = np.zeros((3, 3)) if size_effect_m is None else size_effect_m
        pos = accel_positions(self.lever_arm_m, se)
        self.has_lever = bool(np.any(pos != 0.0))
        self._truth = size_effect_truth(schedule, site, self.lever_arm_m, se, vehicle)
        # the error input's truth: the accelerometers' positions less what the INS removes
        self._err_truth = self._truth
        self._earth_term_m = None
        if compensated_m is not None:
            known = np.asarray(compensated_m, dtype=float).reshape(3, 3)
            err = pos - known
            self._err_truth = size_effect_truth(schedule, site, (0.0, 0.0, 0.0), err, vehicle) \
                if np.any(err != 0.0) else None
            # the INS's rate includes the Earth's: it also removes w_ie x (w_ie x p_hat),
            # which the static truth neglects (VehicleTruth has it: total inertial rate)
            if vehicle is None and np.any(known != 0.0):
                self._earth_term_m = known
        # the rotation centre's truth: what the INS navigates
        self._centre = None
        if self._err_truth is not None and (self.has_lever or compensated_m is not None):
            self._centre = truth_for(schedule, site) if vehicle is None else \
                VehicleTruth(schedule, vehicle)
        self._last: tuple | None = None

    def _get(self, k0: int, k1: int) -> tuple:
        if self._last is not None and self._last[0] == (k0, k1):
            return self._last[1]
        t = sample_times_ns(self.rate_hz, k0, k1 + 1)
        dth, dv = self._truth.increments(t)
        tm = t[:-1] + (t[1:] - t[:-1]) // 2
        q_vi = self.schedule.rot_vehicle_imu(tm)
        if self.vehicle is None:
            q_nv = np.broadcast_to(self.site.rot_n_vehicle, q_vi.shape)
        else:
            st = self.vehicle.state(tm)
            q_nv = st.rot_n_vehicle
            if self.frame == "ecef":
                q_nv = quat_mul(dcm_to_quat(earth.dcm_earth_n(st.lat_rad, st.lon_rad)), q_nv)
        q = quat_mul(q_nv, q_vi)
        lever, steps = self._lever_input(t, dv, q)
        self._last = ((k0, k1), (t, dth, dv, q, lever, steps))
        return self._last[1]

    def _lever_input(self, t: NDArray, dv: NDArray, q: NDArray
                     ) -> tuple[NDArray | None, NDArray | None]:
        """The lever-arm error input of the samples (N, 3) and its velocity steps (N, 3),
        block axes [m/s]; ``(None, None)`` when there is none."""
        lever = steps = None
        if self._centre is not None:
            err = self._err_truth
            lever = (dv if err is self._truth else err.increments(t)[1]) \
                - self._centre.increments(t)[1]
            # the velocity steps where the gimbal rate jumps: Truth's own (the same
            # boundaries and vectors the simulator's truth adds to dv)
            steps = np.zeros_like(dv)
            if hasattr(err, "_add_rate_steps"):
                err._add_rate_steps(t, steps)
        if self._earth_term_m is not None:
            w = quat_rotate(quat_conj(q), earth.earth_rate_n(self.site.lat_rad))   # (N, 3)
            dt = np.diff(t) / NS
            extra = np.empty_like(dv)
            for i in range(3):
                extra[:, i] = np.cross(w, np.cross(w, self._earth_term_m[i]))[:, i] * dt
            lever = -extra if lever is None else lever - extra
            steps = np.zeros_like(dv) if steps is None else steps
        return lever, steps

    def get(self, k0: int, k1: int) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """``(t_ns (N+1,), dtheta_b (N, 3), dv_b (N, 3), rot_n_imu at the middles (N, 4))``
        of samples ``k0+1 .. k1``; ``dv_b`` is what the accelerometers feel (with the
        lever arm)."""
        return self._get(k0, k1)[:4]

    def lever_dv(self, k0: int, k1: int) -> NDArray | None:
        """The lever-arm part of ``dv_b`` (sensors minus rotation centre) of samples
        ``k0+1 .. k1`` (N, 3) [m/s, block axes]; None without a lever arm."""
        return self._get(k0, k1)[4]

    def lever_steps(self, k0: int, k1: int) -> NDArray | None:
        """The velocity steps ``d(omega) x r`` within :meth:`lever_dv` (N, 3), in the
        samples whose intervals hold the rate jumps (zero elsewhere); None without a
        lever arm."""
        return self._get(k0, k1)[5]


def linear_unit_inputs(C: NDArray, dt: NDArray, dtheta: NDArray, dv: NDArray, A: NDArray,
                       per_step: int) -> NDArray:
    """Summed ENU error increments (K, 6, nc) of ``nc`` IMU error models that are linear with
    constant coefficients (:meth:`rins_imu_sim.model.ImuModel.linear_error_matrices`).

    Per sample the error is ``C A_g (dt, dtheta)`` and ``C A_a (dt, dv)``, so a step's sum
    is ``sum_rc T[a, r, c] A[r, c]`` with ``T = sum_samples C[:, r] x[c]`` formed once for
    every model: what :meth:`NavErrorInputs.steps` gives for each (the errors formed
    directly rather than as ``measured - true``: equal to rounding).

    Parameters
    ----------
    C : (N, 3, 3)
        ``rot_n_imu`` at the samples' middles (:meth:`TruthSamples.get`).
    dt : (N,)
        Sample lengths [s].
    dtheta, dv : (N, 3)
        True increments [rad], [m/s] (block axes).
    A : (nc, 2, 3, 4)
        The models' ``(A_gyro, A_accel)``.
    per_step : int
        Samples per grid step (``N`` a whole number of them).
    """
    n = len(dt)
    K = n // per_step
    C9 = np.ascontiguousarray(C.reshape(K, per_step, 9).transpose(0, 2, 1))   # (K, 9, m)
    out = np.empty((K, 6, len(A)))
    for s, inc in ((0, dtheta), (1, dv)):
        x = np.concatenate([dt[:, None], inc], axis=1).reshape(K, per_step, 4)
        T = np.matmul(C9, x).reshape(K, 3, 3, 4)                               # (K, a, r, c)
        out[:, 3 * s:3 * s + 3] = np.einsum("karc,nrc->kan", T, A[:, s])
    return out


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
    truth : TruthSamples, optional
        Shared with other inputs measuring the same samples (default: one of this
        ``imu``'s lever arm, on ``vehicle``).
    vehicle : rins_kinematics.vehicle.Vehicle, optional
        A moving vehicle (its motion is not periodic: no cycle is reused; nor with a
        lever arm, see ``__init__``).
    compensated_m : (3, 3) array_like, optional
        The accelerometer positions the INS compensates (:class:`TruthSamples`).
    frame : {"enu", "ecef"}
        The frame of the increments (:class:`TruthSamples`; ``ecef`` needs a vehicle).

    The lever-arm specific force of the truth (:meth:`TruthSamples.lever_dv`) is an
    error: it is added to the accelerometer input.
    """

    #: Grid steps generated per block on the sequential path (bounds memory).
    BLOCK_STEPS = 1800

    def __init__(self, schedule, site: Site, imu: ImuConfig, samples_per_step: int,
                 truth: TruthSamples | None = None, vehicle=None,
                 compensated_m: ArrayLike | None = None, frame: str = "enu"):
        self.schedule = schedule
        self.site = site
        self.imu = imu
        self.rate_hz = float(imu.rate_hz)
        self.m = int(samples_per_step)
        self._truth = truth if truth is not None else TruthSamples(
            schedule, site, self.rate_hz, imu.lever_arm_m, vehicle, imu.accel.size_effect_m,
            compensated_m, frame)
        # a moving vehicle's motion does not repeat with the cycle; with a lever arm the
        # velocity step of a turn ending on the cycle boundary belongs to the next
        # cycle's first sample, which the first cycle (starting at rest) lacks: periodic
        # from the second cycle on (the first is kept apart, ``_first``)
        periodic = _time_invariant(imu) and self._truth.vehicle is None
        self._period_steps = self._find_period() if periodic else None
        self._cache: tuple[NDArray, NDArray | None] | None = None
        self._first: tuple[NDArray, NDArray | None] | None = None
        self._model: ImuModel | None = None
        self._next_step = 0

    def _find_period(self) -> int | None:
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

    def _samples(self, model: ImuModel, k0: int, k1: int) -> tuple[NDArray, NDArray | None]:
        """ENU error increments (N, 6) of samples k0+1..k1 (rad, m/s) and, with a lever
        arm, their first moments within their grid steps (N, 6), else None (``k0`` a grid
        boundary).

        The discretisation replaces the input within a step by its mean; an input ``a``
        at ``tau`` into the step moves the state at the step's end by ``F G (h/2 - tau) a``
        more (to first order in ``F h``, 1e-3). The sensor errors are small and slow
        enough for that not to matter (module doc of :mod:`rins_analytic.dynamics`), but the
        lever arm's specific force is neither: its velocity steps at the rate jumps
        (impulses, ``tau`` the start of their sample) and the centripetal term turning
        with the gimbal within a step move the position by millimetres a turn. So with a
        lever arm the moments ``(h/2 - tau) a`` (``tau`` the sample's middle, or its start
        for the steps) are returned and the model adds ``F G moment``
        (:meth:`rins_analytic.dynamics.LinearErrorModel.step`).
        """
        t, dth, dv, q = self._truth.get(k0, k1)
        dth_m, dv_m, _ = model.measure(t, dth, dv, temperature=False)
        out = np.empty((len(dth), 6))
        out[:, :3] = rotate_to_nav(q, dth_m - dth)
        lever = self._truth.lever_dv(k0, k1)
        err_dv = dv_m - dv if lever is None else dv_m - dv + lever
        out[:, 3:] = rotate_to_nav(q, err_dv)
        if lever is None:
            return out, None
        steps_n = rotate_to_nav(q, self._truth.lever_steps(k0, k1))
        i = np.arange(len(dth))
        tau = (t[:-1] - t[(i // self.m) * self.m]) / NS           # sample start in its step
        dt = np.diff(t) / NS
        half = 0.5 * self.m / self.rate_hz
        moment = out * (half - tau - 0.5 * dt)[:, None]
        moment[:, 3:] += steps_n * (0.5 * dt)[:, None]             # impulses at the start
        return out, moment

    def _new_model(self) -> ImuModel:
        return ImuModel(self.imu)

    def steps(self, j0: int, j1: int) -> NDArray:
        """Summed increments of grid steps ``j0 .. j1 - 1``, shape (K, 6)."""
        return self.steps_with_moments(j0, j1)[0]

    def steps_with_moments(self, j0: int, j1: int) -> tuple[NDArray, NDArray | None]:
        """:meth:`steps` and the summed impulse moments of those steps (K, 6) [m/s s], or
        None when there are none (no lever arm; see :meth:`_samples`)."""
        if self._period_steps is not None:
            return self._periodic(j0, j1)
        if self._model is None or j0 != self._next_step:
            if j0 < self._next_step or self._model is None:
                self._model, self._next_step = self._new_model(), 0
            if j0 > self._next_step:        # skip ahead (the model is sequential)
                self.steps(self._next_step, j0)
        out, moments = [], []
        j = j0
        while j < j1:
            jb = min(j1, j + self.BLOCK_STEPS)
            s, mom = self._samples(self._model, j * self.m, jb * self.m)
            out.append(grid_sum(s, self.m))
            if mom is not None:
                moments.append(grid_sum(mom, self.m))
            j = jb
        self._next_step = j1
        if not out:
            return np.zeros((0, 6)), None
        return np.concatenate(out), (np.concatenate(moments) if moments else None)

    def _periodic(self, j0: int, j1: int) -> tuple[NDArray, NDArray | None]:
        """:meth:`steps_with_moments` of periodic inputs: one cycle computed and read
        back (with a lever arm the second cycle, the first one apart)."""
        P, m = self._period_steps, self.m
        if self._cache is None:
            lever = self._truth.has_lever
            s, mom = self._samples(self._new_model(), 0, (2 if lever else 1) * P * m)
            sums = grid_sum(s, m)
            msum = None if mom is None else grid_sum(mom, m)
            self._cache = (sums[-P:], None if msum is None else msum[-P:])
            self._first = (sums[:P], None if msum is None else msum[:P]) if lever else None
        j = np.arange(j0, j1)
        (c, cm), first = self._cache, self._first
        out = c[j % P]
        mom = None if cm is None else cm[j % P]
        if first is not None and j0 < P:
            early = j < P
            out[early] = first[0][j[early]]
            if mom is not None:
                mom[early] = first[1][j[early]]
        return out, mom

    def partial(self, j: int, r: int) -> NDArray:
        """Increments of the first ``r`` samples of step ``j`` (a final partial step),
        shape (1, 6), computed with a fresh model (deterministic, time-invariant case)
        or by continuing the sequential one."""
        if self._period_steps is not None:
            P = self._period_steps
            if self._truth.has_lever:     # periodic from the second cycle on
                jj = j if j < P else P + j % P
            else:
                jj = j % P
            s = self._samples(self._new_model(), 0, jj * self.m + r)[0]
            return s[jj * self.m:].sum(axis=0, keepdims=True)
        if self._model is None or self._next_step != j:
            self.steps(0, 0)
            self._model, self._next_step = self._new_model(), 0
            self.steps(0, j)
        # a copy measures the partial step: the sequential model stays at step j
        s = self._samples(copy.deepcopy(self._model), j * self.m, j * self.m + r)[0]
        return s.sum(axis=0, keepdims=True)


__all__ = ["grid_sum", "rotate_to_nav", "linear_unit_inputs", "samples_per_step", "deterministic_config",
           "TruthSamples", "NavErrorInputs"]
