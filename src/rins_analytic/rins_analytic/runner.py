"""The linear error model over a whole scenario (ROS-free): what ``./rins analyze`` plots.

:func:`run_linear_model` drives :class:`rins_analytic.dynamics.LinearErrorModel` with
every deterministic IMU error term (:class:`rins_analytic.inputs.NavErrorInputs` of
:func:`rins_analytic.inputs.deterministic_config`) from the ``ins.initial_*`` errors
(:func:`initial_state`) and returns the error history on its grid.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rins_common import earth
from rins_common.conventions import VERTICAL_HOLD
from rins_common.rotation import quat_conj, quat_rotate
from rins_common.site import Site
from rins_common.timing import stamps_of
from rins_common.units import ARCSEC, DEG, NMI, NS
from rins_kinematics import installation
from rins_kinematics.vehicle import Vehicle
from rins_turntable.encoder import attitude_error_vehicle as encoder_attitude_error

from .dynamics import (
    DV,
    HELD_STATES,
    I_DH,
    I_DLAT,
    I_DLON,
    I_DVU,
    PHI,
    LinearErrorModel,
    position_errors_m,
)
from .ecef import EcefErrorModel
from .gravity_input import GravityInput
from .inputs import NavErrorInputs, deterministic_config, samples_per_step
from .moving import MovingErrorModel, position_errors_along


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
        Error state at those times (:data:`rins_analytic.dynamics.STATE_NAMES`).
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
                     chunk_steps: int = 21600, frame: str | None = None) -> LinearModelResult:
    """The linear error model over a whole scenario (every deterministic IMU error term).

    Parameters
    ----------
    scenario : rins_tools.scenario.Scenario
        Validated scenario (site, turntable, imu, ins and, when present, vehicle sections
        are used). A moving vehicle (``vehicle.motion`` moored or transit) runs the
        moving-base model (:mod:`rins_analytic.moving`); the static one today's.
    duration_s : float, optional
        Default: the scenario's ``duration_s``.
    step_s : float
        Grid step [s]; rounded to whole IMU samples.
    chunk_steps : int
        Grid steps per vectorised chunk (bounds memory; the result does not depend on it).
    frame : {None, "enu", "ecef"}
        The moving-base model's frame: ``enu`` the paper's form
        (:mod:`rins_analytic.moving`), ``ecef`` the Earth-frame form valid through the
        poles (:mod:`rins_analytic.ecef`); None (default): ``ecef`` for a track that comes
        within :data:`POLE_MARGIN_DEG` of a pole, where the ENU form is singular, else
        ``enu``. Ignored for the static vehicle.
    """
    t_start = time.perf_counter()
    site, ins, imu = scenario.site, scenario.ins, scenario.imu
    dur = float(scenario.duration_s if duration_s is None else duration_s)
    rate = float(imu.rate_hz)
    m = samples_per_step(rate, step_s)
    n_samples = int(round(dur * rate))
    n_full, rem = divmod(n_samples, m)
    vehicle = moving_vehicle(scenario)
    compensated = ins.accel_positions_m if getattr(ins, "lever_arm_compensation", False) \
        else None                 # the lever-arm terms the INS removes (inputs module doc)
    # the joints' actual motion (turntable.servo.*) in the real gimbal geometry
    # (turntable.geometry.*, imu.mounting_misalignment_arcsec): when and where the sensor
    # errors point
    block = scenario.turntable.block_schedule(imu.mounting_misalignment_arcsec)
    polar = _model_frame(frame, vehicle, stamps_of(rate, np.array([0, n_samples]))) == "ecef"
    inputs = NavErrorInputs(block, site, deterministic_config(imu), m,
                            vehicle=vehicle, compensated_m=compensated,
                            frame="ecef" if polar else "enu")
    t_ns = stamps_of(rate, np.append(np.arange(0, n_full + 1, dtype=np.int64) * m,
                                     [n_samples] if rem else []).astype(np.int64))
    # the truth's actual gravity against the INS's normal gravity (site.gravity.*)
    gravity = GravityInput(site, rate, m, vehicle, frame="ecef" if polar else "enu")
    if polar:
        x, north, east, up = _run_ecef(vehicle, ins, _WithGravity(inputs, gravity), t_ns,
                                       n_full, rem, chunk_steps)
    elif vehicle is None:
        x = _run_static(site, ins, _WithGravity(inputs, gravity), m / rate, n_full, rem,
                        chunk_steps)
        north, east, up = position_errors_m(site, x)
    else:
        x = _run_moving(vehicle, ins, _WithGravity(inputs, gravity), rate, m, t_ns, n_full,
                        rem, chunk_steps)
        north, east, up = position_errors_along(vehicle, t_ns, x)
    return LinearModelResult(t_ns=t_ns, states=x, north_m=north, east_m=east, up_m=up,
                             lat_error_arcsec=x[:, I_DLAT] / ARCSEC,
                             lon_error_arcsec=x[:, I_DLON] / ARCSEC,
                             wall_s=time.perf_counter() - t_start)


def attitude_error_vehicle(scenario, result: LinearModelResult) -> NDArray:
    """The INS's vehicle attitude error on the model's grid, (K+1, 3) [rad], vehicle axes.

    The INS reports ``rot_n_vehicle = rot_n_imu Q^T`` with ``Q`` the nominal gimbal of the
    encoder readings; with the block's error ``phi`` (this model's ``PHI``, ENU:
    ``C_hat = (I - [phi x]) C``) and the gimbal geometry's ``phi_v``
    (:func:`rins_kinematics.installation.attitude_error_vehicle`) it is the true one times
    ``exp(phi_v - rot_vehicle_n phi)``, and the encoders' deterministic angle errors
    (``turntable.encoder.<joint>.scale_ppm``, harmonics) take their misplacement of the
    block (:func:`rins_turntable.encoder.attitude_error_vehicle`) off that; this returns
    the sum (small angles: near level, its x, y, z are the roll, pitch and yaw errors;
    the encoders' noise, quantization and latency are not in it).

    Parameters
    ----------
    scenario : rins_tools.scenario.Scenario
        The scenario :func:`run_linear_model` ran.
    result : LinearModelResult
        Its result.
    """
    t = result.t_ns
    vehicle = moving_vehicle(scenario)
    q_nv = np.broadcast_to(scenario.site.rot_n_vehicle, (len(t), 4)) if vehicle is None \
        else vehicle.state(t).rot_n_vehicle
    block = -quat_rotate(quat_conj(q_nv), result.states[:, PHI])
    tt = scenario.turntable
    inst = tt.installation(scenario.imu.mounting_misalignment_arcsec)
    angles = tt.joint_schedule().state(t).angles_rad
    # the encoders' deterministic angle errors (scale, harmonics): the reading misplaces
    # the block by encoder.attitude_error_vehicle, the INS's attitude by minus that
    enc = tt.encoder
    d_angles = np.stack([enc.outer.angle_error(angles[:, 0]),
                         enc.inner.angle_error(angles[:, 1])], axis=-1)
    return (block + installation.attitude_error_vehicle(angles, inst)
            - encoder_attitude_error(angles, d_angles))


#: Closest approach to a pole [deg of latitude] below which the linear model runs in ENU
#: (:func:`run_linear_model`'s ``frame``; nearer, the ENU form's ``tan L`` terms grow).
POLE_MARGIN_DEG: float = 1.0


def moving_vehicle(scenario) -> Vehicle | None:
    """The scenario's :class:`rins_kinematics.vehicle.Vehicle` when it moves, else None
    (also for scenario-like objects without a ``vehicle`` section)."""
    cfg = getattr(scenario, "vehicle", None)
    if cfg is None or not cfg.moving:
        return None
    return Vehicle(cfg, scenario.site)


def _model_frame(frame: str | None, vehicle: Vehicle | None, span_ns: NDArray) -> str:
    """The moving-base model's frame (:func:`run_linear_model`'s ``frame``): ``enu`` for
    the static vehicle; for a moving one ``frame`` or, when None, ``ecef`` near a pole."""
    if vehicle is None:
        return "enu"
    if frame is not None:
        return frame
    return "ecef" if nears_pole(vehicle, span_ns) else "enu"


def nears_pole(vehicle: Vehicle, span_ns: NDArray) -> bool:
    """True when the track comes within :data:`POLE_MARGIN_DEG` of a pole over
    ``span_ns`` = (start, end) (sampled every 10 s: the margin is 111 km, 4 h at 15 kn)."""
    t = np.arange(int(span_ns[0]), int(span_ns[1]) + 1, 10 * NS, dtype=np.int64)
    t = np.append(t, int(span_ns[1]))
    top = float(np.max(np.abs(vehicle.state(t).lat_rad)))
    return top > (90.0 - POLE_MARGIN_DEG) * DEG


class _WithGravity:
    """The sensor errors' step inputs plus the gravity disturbance's (same layout)."""

    def __init__(self, inputs: NavErrorInputs, gravity: GravityInput):
        self.inputs, self.gravity = inputs, gravity
        self.rate_hz = inputs.rate_hz

    def steps(self, j0: int, j1: int) -> NDArray:
        return self.steps_with_moments(j0, j1)[0]

    def steps_with_moments(self, j0: int, j1: int) -> tuple[NDArray, NDArray | None]:
        incr, moments = self.inputs.steps_with_moments(j0, j1)
        return (incr + self.gravity.steps(j0, j1) if self.gravity.active else incr), moments

    def partial(self, j: int, r: int) -> NDArray:
        out = self.inputs.partial(j, r)
        return out + self.gravity.partial(j, r) if self.gravity.active else out


def _run_static(site: Site, ins, inputs: NavErrorInputs, h: float, n_full: int, rem: int,
                chunk_steps: int) -> NDArray:
    """Today's model: the moored vehicle, constant dynamics (states (K+1, 9))."""
    model = LinearErrorModel(site, h, ins.vertical, initial_state(site, ins))
    rate = inputs.rate_hz
    states = [model.x[None, :].copy()]
    for j0 in range(0, n_full, chunk_steps):
        j1 = min(n_full, j0 + chunk_steps)
        incr, moments = inputs.steps_with_moments(j0, j1)
        states.append(model.step(incr, moments=moments))
    if rem:
        states.append(model.step(inputs.partial(n_full, rem), h=rem / rate))
    return np.concatenate(states)


def _run_ecef(vehicle: Vehicle, ins, inputs, t_ns: NDArray, n_full: int, rem: int,
              chunk_steps: int) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """The Earth-frame model (:class:`rins_analytic.ecef.EcefErrorModel`): states (K+1, 9)
    in the ENU layout and the north, east, up errors [m] (the contract's convention)."""
    model = EcefErrorModel(vehicle, ins.vertical, initial_state(vehicle.site, ins),
                           held_to_site=not getattr(ins, "external_height", False))
    x_e = _step_through(model, model.x[None, :].copy(), inputs, t_ns, n_full, rem,
                        chunk_steps)
    north, east, up = model.contract_position(t_ns, x_e)
    return model.to_enu(t_ns, x_e), north, east, up


def _run_moving(vehicle: Vehicle, ins, inputs: NavErrorInputs, rate: float, m: int,
                t_ns: NDArray, n_full: int, rem: int, chunk_steps: int) -> NDArray:
    """The moving-base model (:class:`rins_analytic.moving.MovingErrorModel`)."""
    model = MovingErrorModel(vehicle, rate, m, ins.vertical, initial_state(vehicle.site, ins),
                             held_to_site=not getattr(ins, "external_height", False))
    first = model.x[None, :].copy()
    if model.forced_vertical:
        first[0, I_DVU] = -vehicle.state(t_ns[:1]).vel_n[0, 2]
        first[0, I_DH] = vehicle.site.height_m - vehicle.state(t_ns[:1]).height_m[0]
    return _step_through(model, first, inputs, t_ns, n_full, rem, chunk_steps)


def _step_through(model, first: NDArray, inputs, t_ns: NDArray, n_full: int, rem: int,
                  chunk_steps: int) -> NDArray:
    """States (K+1, 9) of a per-step model (``model.step(incr, t_ns)``, the moving-base
    ones) over the grid ``t_ns``: ``first``, then chunk by chunk, then the partial step."""
    states = [first]
    for j0 in range(0, n_full, chunk_steps):
        j1 = min(n_full, j0 + chunk_steps)
        states.append(model.step(inputs.steps(j0, j1), t_ns[j0:j1 + 1]))
    if rem:
        states.append(model.step(inputs.partial(n_full, rem), t_ns[n_full:n_full + 2]))
    return np.concatenate(states)


__all__ = ["initial_state", "LinearModelResult", "run_linear_model", "moving_vehicle",
           "attitude_error_vehicle",
           "nears_pole", "POLE_MARGIN_DEG"]
