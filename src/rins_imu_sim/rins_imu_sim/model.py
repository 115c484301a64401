"""The gyro and accelerometer error models, applied to increments (ROS-free).

Kim et al. (2018) model the sensor errors as (eqs. 3 and 4)

    delta f^b        = B^a(T) + k_s^a(T) f^b + dC^a(T) f^b + w^a                  (3)
    delta omega_ib^b = B^g(T) + k_s^g(T) omega + dC^g(T) omega + dOmega(f, omega, T) + w^g   (4)

with bias ``B``, diagonal scale factor ``k_s``, off-diagonal misalignment ``dC``
(entry ``ij`` = ``Gsf_ij``/``Asf_ij``: sensor i reads an extra ``Gsf_ij * input_j``),
the dither-flexure term ``dOmega`` and white noise ``w``. :class:`ImuModel` adds the
terms a real RLG/accelerometer IMU has (scale-factor asymmetry, accelerometer
quadratic term, Gauss-Markov bias instability, rate random walk, temperature
coefficients, output quantization) and applies everything to the *increments* of
each sample interval ``[t_{k-1}, t_k]`` of length ``dt``. For gyro i (rates
``w = dtheta / dt`` are the interval means; ``dT = Tbar - T_ref`` the interval-mean
temperature offset)::

    dtheta_m,i = dtheta_i
               + (b_i + c_b,i dT) dt                         bias, temperature   (4: B^g(T))
               + (s_i + c_s,i dT) dtheta_i                   scale factor        (4: k_s^g(T))
               + (a_i / 2) |dtheta_i|                        SF asymmetry (+: s + a/2, -: s - a/2)
               + sum_j Gsf_ij dtheta_j                       misalignment        (4: dC^g)
               + sum_j D_ij |w_j| dtheta_j                   dynamic misalignment (4: dOmega)
               + sum_j G_ij dv_j                             g-sensitivity       (4: dOmega)
               + int (b_GM + b_RRW) dt                       bias instability, rate random walk
               + ARW sqrt(dt) n_k                            angle random walk   (4: w^g)

and for accelerometer i (``f = dv / dt``)::

    dv_m,i = dv_i + (b_i + c_b,i dT) dt + (s_i + c_s,i dT) dv_i + (a_i / 2) |dv_i|
           + K2_i dv_i^2 / dt + sum_j Asf_ij dv_j + int b_GM dt + VRW sqrt(dt) n_k

then both are quantized to their pulse weight with the remainder carried to the
next sample (so the sum of the outputs never drifts more than half a pulse from
the sum of the unquantized values).

Noise and chunking
------------------
Each noise source has its own ``numpy.random.Generator`` spawned from
``SeedSequence(imu.seed)`` (fixed child index per source, independent of which
terms are on), and every sequential state (Gauss-Markov biases, random walks,
quantization remainders, the previous interval end) is carried by the model between
calls, so a run split into chunks of any size gives bit-identical output. The
per-sample arithmetic is one compiled kernel (numba via :mod:`rins_common.jit`;
the interpreted code is the reference). The kernel draws each stream's standard
normals itself, one per sample and axis in that order, with numpy's PCG64 step and
ziggurat compiled inline (:mod:`rins_imu_sim.pcg64`, the stream's state carried as a
uint64 array), so the sequence is exactly ``standard_normal((n, 3))`` per chunk (tested),
with no (n, 3) array per stream and about half the cost of numba's ``Generator`` calls.

Gauss-Markov bias ``b`` (sigma, tau): exact discretisation
``b_k = phi b_{k-1} + sigma sqrt(1 - phi^2) n_k``, ``phi = exp(-dt / tau)``,
started from its stationary distribution; its increment is the trapezoid
``(b_{k-1} + b_k) dt / 2``. Rate random walk: ``b_k = b_{k-1} + K sqrt(dt) n_k``,
started at zero, trapezoid increment.

Temperature (``imu.temperature``): the IMU block temperature is

    T(t) = T_amb + R (1 - exp(-t / tau_w)) + A sin(2 pi t / P)

(ambient, self-heating warm-up with time constant ``tau_w``, daily swing); the
error terms use its exact mean over the interval, the published value is
``T(t_k)`` at the stamp.
"""
from __future__ import annotations

import math
from dataclasses import replace
from typing import Any, NamedTuple

import numpy as np
import yaml
from numpy.typing import ArrayLike, NDArray

from rins_common.config import MISALIGNMENT_KEYS, misalignment_matrix
from rins_common.jit import njit
from rins_common.units import ARCSEC, DEG_H, DEG_S, G0, NS, PPM, UG

from .config import NOISE_TERMS, AccelConfig, GyroConfig, ImuConfig, TemperatureConfig
from .pcg64 import standard_normal, stream_of

#: Child index of each generator under ``SeedSequence(imu.seed)``: the random constants'
#: and one per noise term that draws (``NoiseTerm.stream`` of
#: :data:`rins_imu_sim.config.NOISE_TERMS`; never renumber: the same seed must keep
#: giving the same run).
STREAMS: dict[str, int] = {"constants": 0, **{t.name: t.stream for t in NOISE_TERMS
                                              if t.stream is not None}}

#: The random constants, in draw order; each has its own generator spawned from the
#: ``constants`` stream (so switching one on never changes another's draw).
CONSTANT_TERMS: tuple[tuple[str, str, str, int], ...] = (
    ("gyro", "bias_deg_h", "bias_sigma_deg_h", 3),
    ("gyro", "scale_factor_ppm", "scale_factor_sigma_ppm", 3),
    ("gyro", "misalignment_arcsec", "misalignment_sigma_arcsec", 6),
    ("accel", "bias_ug", "bias_sigma_ug", 3),
    ("accel", "scale_factor_ppm", "scale_factor_sigma_ppm", 3),
    ("accel", "misalignment_arcsec", "misalignment_sigma_arcsec", 6),
)


def resolve_constants(config: ImuConfig) -> ImuConfig:
    """The configuration with every random constant drawn and folded in.

    Each ``value`` with a nonzero ``*_sigma_*`` becomes ``value + sigma * N(0, 1)``
    (per axis / per misalignment term) and its sigma becomes 0, so the returned
    config describes the values in effect and, used as a scenario's ``imu``
    section, reproduces the same run exactly (the noise streams do not depend on
    the constants).
    """
    const_ss = np.random.SeedSequence(config.seed).spawn(len(STREAMS))[STREAMS["constants"]]
    children = const_ss.spawn(len(CONSTANT_TERMS))
    sections: dict[str, Any] = {"gyro": config.gyro, "accel": config.accel}
    for (sec, key, sigma_key, n), ss in zip(CONSTANT_TERMS, children):
        z = np.random.Generator(np.random.PCG64(ss)).standard_normal(n)
        part = sections[sec]
        sigma = float(getattr(part, sigma_key))
        if sigma == 0.0:
            continue
        value = getattr(part, key)
        if n == 3:
            new: Any = tuple(float(v) + sigma * float(d) for v, d in zip(value, z))
        else:
            new = {k: float(value[k]) + sigma * float(d) for k, d in zip(MISALIGNMENT_KEYS, z)}
        sections[sec] = replace(part, **{key: new, sigma_key: 0.0})
    return replace(config, gyro=sections["gyro"], accel=sections["accel"])


def temperature_degc(temp: TemperatureConfig, t_ns: ArrayLike) -> NDArray:
    """IMU block temperature ``T(t)`` [degC] at the times ``t_ns`` (see module doc)."""
    t = np.asarray(t_ns, dtype=np.int64) / NS
    return (temp.ambient_degc + temp.warmup_rise_degc * -np.expm1(-t / temp.warmup_tau_s)
            + temp.daily_amplitude_degc * np.sin(2.0 * np.pi * t / temp.daily_period_s))


class ImuModel:
    """Chunk-oriented error model of the RLG/accelerometer IMU.

    Parameters
    ----------
    config : ImuConfig
        Validated ``imu.*`` keys. Random constants are drawn from ``config.seed`` at
        construction (:func:`resolve_constants`); :attr:`effective` holds the result.

    Notes
    -----
    Call :meth:`measure` with consecutive chunks (each chunk's first boundary is the
    previous chunk's last). The model keeps every sequential state between calls.
    """

    def __init__(self, config: ImuConfig):
        self.config = config
        self.effective = resolve_constants(config)
        streams = np.random.SeedSequence(config.seed).spawn(len(STREAMS))
        self._rng = {name: np.random.Generator(np.random.PCG64(streams[i]))
                     for name, i in STREAMS.items() if name != "constants"}
        self._p = _parameters(self.effective)
        # the noise streams drawn from: those of the terms switched on
        self._draws = frozenset(t.name for t in NOISE_TERMS
                                if t.name in self._rng and t.si(self.effective) > 0)
        self._noise_on = _Noise._make(name in self._draws for name in _Noise._fields)
        g, a = self.effective.gyro, self.effective.accel
        # the sequential state the kernel carries (the last stamp is checked here)
        self._state = np.zeros(1, dtype=STATE)
        if g.bias_instability_deg_h > 0:   # stationary start
            self._state["gyro_gm"] = (self._rng["gyro_bias_instability"].standard_normal(3)
                                      * self._p[0]["gyro"]["gm_sigma"])
        if a.bias_instability_ug > 0:
            self._state["accel_gm"] = (self._rng["accel_bias_instability"].standard_normal(3)
                                       * self._p[0]["accel"]["gm_sigma"])
        # the kernel draws from the streams itself, sample by sample in (sample, axis)
        # order: the same sequence as standard_normal((n, 3)) per chunk, no (n, 3) arrays;
        # each stream's PCG64 state is carried as a uint64 array from here on (pcg64)
        self._noise = _Noise._make(stream_of(self._rng[name]) for name in _Noise._fields)
        self._t_last: int | None = None

    # -- the values in effect ---------------------------------------------------------
    def error_model_fields(self) -> dict[str, Any]:
        """The fields of ``rins_msgs/ImuErrorModel`` (values in effect, message units)."""
        g, a = self.effective.gyro, self.effective.accel
        return {
            "seed": int(self.config.seed),
            "gyro_bias_deg_h": [float(v) for v in g.bias_deg_h],
            "gyro_scale_factor_ppm": [float(v) for v in g.scale_factor_ppm],
            "gyro_misalignment_arcsec": [float(g.misalignment_arcsec[k]) for k in MISALIGNMENT_KEYS],
            "gyro_arw_deg_rth": float(g.arw_deg_rth),
            "accel_bias_ug": [float(v) for v in a.bias_ug],
            "accel_scale_factor_ppm": [float(v) for v in a.scale_factor_ppm],
            "accel_misalignment_arcsec": [float(a.misalignment_arcsec[k])
                                          for k in MISALIGNMENT_KEYS],
            "accel_vrw_ug_rthz": float(a.vrw_ug_rthz),
            "yaml": self.effective_yaml(),
        }

    def effective_yaml(self) -> str:
        """The resolved ``imu`` section (random constants drawn, sigmas 0) as YAML."""
        return yaml.safe_dump(self.effective.to_dict(), sort_keys=False)

    def white_noise_psd(self) -> tuple[float, float]:
        """``(ARW^2 [rad^2/s], VRW^2 [(m/s)^2/s])``: divide by dt for the rate and
        acceleration variance of one sample (the ``sensor_msgs/Imu`` covariances)."""
        return self._p[0]["gyro"]["arw"] ** 2, self._p[0]["accel"]["vrw"] ** 2

    #: The parameters :meth:`linear_error_matrices` needs at zero.
    _NONLINEAR = {"gyro": ("asymmetry", "bias_tc", "scale_factor_tc", "dynamic_misalignment",
                           "g_sensitivity", "arw", "gm_sigma", "rrw", "pulse"),
                  "accel": ("asymmetry", "quadratic", "bias_tc", "scale_factor_tc", "vrw",
                            "gm_sigma", "pulse")}

    def linear_error_matrices(self) -> tuple[NDArray, NDArray]:
        """``(A_gyro, A_accel)``, each (3, 4): the errors ``measured - true`` of a sample
        are ``A_gyro (dt, dtheta)`` [rad] and ``A_accel (dt, dv)`` [m/s] (block axes; ``dt``
        [s], the increments [rad], [m/s]), for a configuration whose only errors are the
        constant biases, scale factors and misalignments (the module doc's equations with
        every other term zero): ``A = [b | diag(s) + Gsf]``. What the covariance tracker
        uses for its unit constants on a moving vehicle, where nothing repeats and the
        24 unit models would otherwise run over every sample.

        Raises
        ------
        ValueError
            Another term (asymmetry, quadratic, dynamic misalignment, g-sensitivity, a
            temperature coefficient, noise, quantization) is not zero.
        """
        p = self._p[0]
        out = []
        for sec in ("gyro", "accel"):
            for name in self._NONLINEAR[sec]:
                if np.any(p[sec][name] != 0.0):
                    raise ValueError(f"imu.{sec}: {name} is not zero; the errors are not "
                                     "linear with constant coefficients")
            A = np.zeros((3, 4))
            A[:, 0] = p[sec]["bias"]
            A[:, 1:] = np.diag(p[sec]["scale_factor"]) + p[sec]["misalignment"]
            out.append(A)
        return out[0], out[1]

    # -- the measurement ----------------------------------------------------------------
    def measure(self, t_ns: ArrayLike, dtheta_true: ArrayLike, dv_true: ArrayLike,
                errors_only: bool = False, temperature: bool = True
                ) -> tuple[NDArray, NDArray, NDArray]:
        """Measured increments over ``[t_ns[i], t_ns[i+1]]``.

        Parameters
        ----------
        t_ns : (N+1,) int64
            Interval boundaries [ns]; ``t_ns[0]`` must equal the previous call's last.
        dtheta_true : (N, 3)
            True angle increments [rad], IMU block axes.
        dv_true : (N, 3)
            True velocity increments [m/s], IMU block axes.
        errors_only : bool
            Return the errors ``measured - true`` before quantization, formed directly
            (not as a difference of two large numbers): for tests and error analysis.
            Quantization is then not applied (its remainders do not advance).
        temperature : bool
            Also return the temperature at the stamps; False (the batch engine, which
            publishes none) skips it and returns an empty array in its place. The
            increments do not depend on it.

        Returns
        -------
        dtheta_meas : (N, 3) [rad]
        dv_meas : (N, 3) [m/s]
        temperature_degc : (N,)
            IMU temperature at the stamps ``t_ns[1:]`` [degC].
        """
        t = np.asarray(t_ns, dtype=np.int64)
        dth = np.ascontiguousarray(dtheta_true, dtype=float)
        dv = np.ascontiguousarray(dv_true, dtype=float)
        n = len(t) - 1
        if n < 0 or dth.shape != (n, 3) or dv.shape != (n, 3):
            raise ValueError(f"shapes: t_ns {t.shape} needs increments ({n}, 3); got "
                             f"{dth.shape} and {dv.shape}")
        if self._t_last is not None and n >= 0 and int(t[0]) != self._t_last:
            raise ValueError(f"chunks must be consecutive: this chunk starts at {int(t[0])} ns, "
                             f"the previous one ended at {self._t_last} ns")
        if n == 0:
            return np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0)
        out = _Out(dtheta=np.empty((n, 3)), dv=np.empty((n, 3)),
                   temperature_degc=np.empty(n if temperature else 0))
        _kernel(t, dth, dv, self._p, self._noise, self._noise_on, self._state, out, errors_only)
        self._t_last = int(t[-1])
        return out.dtheta, out.dv, out.temperature_degc


#: The noise terms by name (their keys, SI units and correlation times).
_TERM = {t.name: t for t in NOISE_TERMS}

# -- the records crossing the kernel boundary ----------------------------------------------
# Constants and state are numpy structured arrays of length 1, noise and outputs named
# tuples of arrays: the kernel reads every value by its name (numba compiles a field
# access to a fixed offset), never by a position.

_F8 = np.float64

#: SI gyro parameters (module doc: the gyro equation).
GYRO = np.dtype([
    ("bias", _F8, (3,)),                 # b [rad/s]
    ("scale_factor", _F8, (3,)),         # s [-]
    ("asymmetry", _F8, (3,)),            # a [-]
    ("bias_tc", _F8, (3,)),              # c_b [rad/s/degC]
    ("scale_factor_tc", _F8, (3,)),      # c_s [1/degC]
    ("misalignment", _F8, (3, 3)),       # Gsf [-]
    ("dynamic_misalignment", _F8, (3, 3)),  # D [rad per rad/s]
    ("g_sensitivity", _F8, (3, 3)),      # G [rad/s per m/s^2]
    ("arw", _F8),                        # [rad/sqrt(s)]
    ("gm_sigma", _F8),                   # bias instability [rad/s]
    ("gm_tau", _F8),                     # its correlation time [s]
    ("rrw", _F8),                        # [rad/s/sqrt(s)]
    ("pulse", _F8),                      # pulse weight [rad] (0: not quantized)
], align=True)

#: SI accelerometer parameters (module doc: the accelerometer equation).
ACCEL = np.dtype([
    ("bias", _F8, (3,)),                 # b [m/s^2]
    ("scale_factor", _F8, (3,)),         # s [-]
    ("asymmetry", _F8, (3,)),            # a [-]
    ("quadratic", _F8, (3,)),            # K2 [1/(m/s^2)]
    ("bias_tc", _F8, (3,)),              # c_b [m/s^2/degC]
    ("scale_factor_tc", _F8, (3,)),      # c_s [1/degC]
    ("misalignment", _F8, (3, 3)),       # Asf [-]
    ("vrw", _F8),                        # [m/s/sqrt(s)]
    ("gm_sigma", _F8),                   # bias instability [m/s^2]
    ("gm_tau", _F8),                     # its correlation time [s]
    ("pulse", _F8),                      # pulse weight [m/s] (0: not quantized)
], align=True)

#: The temperature model: the fields of :class:`TemperatureConfig`, by name.
TEMPERATURE = np.dtype([(name, _F8) for name in (
    "ambient_degc", "warmup_rise_degc", "warmup_tau_s", "daily_amplitude_degc",
    "daily_period_s", "reference_degc")], align=True)

#: Everything constant over a run that the kernel needs.
PARAMETERS = np.dtype([("gyro", GYRO), ("accel", ACCEL), ("temperature", TEMPERATURE)],
                      align=True)

#: The sequential state carried between calls (updated in place by the kernel).
STATE = np.dtype([
    ("gyro_gm", _F8, (3,)),              # Gauss-Markov bias [rad/s]
    ("gyro_rrw", _F8, (3,)),             # rate random walk bias [rad/s]
    ("accel_gm", _F8, (3,)),             # Gauss-Markov bias [m/s^2]
    ("gyro_remainder", _F8, (3,)),       # quantization remainder [rad]
    ("accel_remainder", _F8, (3,)),      # quantization remainder [m/s]
], align=True)


class _Noise(NamedTuple):
    """One field per noise stream (:data:`STREAMS`): what the kernel draws from
    (:func:`rins_imu_sim.pcg64.stream_of`: the PCG64 state as a (4,) uint64 array advanced
    in place, or the Generator when interpreted), or (the kernel's ``on`` record) whether
    its term draws; built by stream name, so a renamed stream fails loudly."""

    gyro_arw: Any
    gyro_bias_instability: Any
    gyro_rrw: Any
    accel_vrw: Any
    accel_bias_instability: Any


if set(_Noise._fields) != set(STREAMS) - {"constants"}:
    raise ImportError(f"rins_imu_sim.model: the kernel's noise record {_Noise._fields} does not "
                      f"match the noise streams {tuple(STREAMS)}")

class _Out(NamedTuple):
    """What the kernel writes: one row per sample (the arrays :meth:`ImuModel.measure`
    returns)."""

    dtheta: NDArray               # (N, 3) [rad]
    dv: NDArray                   # (N, 3) [m/s]
    temperature_degc: NDArray     # (N,) at the stamps


def _parameters(cfg: ImuConfig) -> NDArray:
    """The :data:`PARAMETERS` record (length 1) for the kernel, from the resolved config."""
    g: GyroConfig = cfg.gyro
    a: AccelConfig = cfg.accel
    tc: TemperatureConfig = cfg.temperature
    rec = np.zeros(1, dtype=PARAMETERS)
    pg, pa, pt = rec[0]["gyro"], rec[0]["accel"], rec[0]["temperature"]
    for name in TEMPERATURE.names:
        pt[name] = getattr(tc, name)
    pg["bias"] = np.asarray(g.bias_deg_h) * DEG_H
    pg["scale_factor"] = np.asarray(g.scale_factor_ppm) * PPM
    pg["asymmetry"] = np.asarray(g.scale_factor_asymmetry_ppm) * PPM
    pg["bias_tc"] = np.asarray(g.bias_tc_deg_h_per_degc) * DEG_H
    pg["scale_factor_tc"] = np.asarray(g.scale_factor_tc_ppm_per_degc) * PPM
    pg["misalignment"] = misalignment_matrix(g.misalignment_arcsec, ARCSEC)
    pg["dynamic_misalignment"] = misalignment_matrix(g.dynamic_misalignment_arcsec_per_deg_s,
                                                     ARCSEC / DEG_S)
    gs = misalignment_matrix(g.g_sensitivity_cross_deg_h_per_g, DEG_H / G0)
    gs[np.diag_indices(3)] = np.asarray(g.g_sensitivity_deg_h_per_g) * (DEG_H / G0)
    pg["g_sensitivity"] = gs
    pa["bias"] = np.asarray(a.bias_ug) * UG
    pa["scale_factor"] = np.asarray(a.scale_factor_ppm) * PPM
    pa["asymmetry"] = np.asarray(a.scale_factor_asymmetry_ppm) * PPM
    pa["quadratic"] = np.asarray(a.quadratic_ug_per_g2) * (UG / (G0 * G0))
    pa["bias_tc"] = np.asarray(a.bias_tc_ug_per_degc) * UG
    pa["scale_factor_tc"] = np.asarray(a.scale_factor_tc_ppm_per_degc) * PPM
    pa["misalignment"] = misalignment_matrix(a.misalignment_arcsec, ARCSEC)
    # the noise terms: sizes in SI and correlation times from their one declaration
    for part, field, term in ((pg, "arw", "gyro_arw"), (pg, "gm_sigma", "gyro_bias_instability"),
                              (pg, "rrw", "gyro_rrw"), (pg, "pulse", "gyro_quantization"),
                              (pa, "vrw", "accel_vrw"), (pa, "gm_sigma", "accel_bias_instability"),
                              (pa, "pulse", "accel_quantization")):
        part[field] = _TERM[term].si(cfg)
    pg["gm_tau"] = _TERM["gyro_bias_instability"].tau_s(cfg)
    pa["gm_tau"] = _TERM["accel_bias_instability"].tau_s(cfg)
    return rec


@njit
def _sequential(e, x, dt, b, r, rem, z_b, z_r, z_w, phi, q, k_r, k_w, pulse, has_b, has_r,
                has_w, errors_only):
    """One axis' sequential terms (module doc) for one sample: to its deterministic error
    ``e`` add the Gauss-Markov bias ``b`` (``phi``, ``q``), the rate random walk ``r``
    (``k_r = K sqrt(dt)``) and the white noise ``k_w z_w`` (those switched on), then
    quantize ``x + e`` to ``pulse`` with the remainder ``rem``; returns
    ``(output, b, r, rem)``: the output is the error itself with ``errors_only``."""
    if has_b:
        b1 = phi * b + q * z_b
        e += 0.5 * (b + b1) * dt
        b = b1
    if has_r:
        r1 = r + k_r * z_r
        e += 0.5 * (r + r1) * dt
        r = r1
    if has_w:
        e += k_w * z_w
    if errors_only:
        return e, b, r, rem
    m = x + e
    if pulse > 0.0:
        # RLG counts: whole pulses out, the fraction carried (never accumulates)
        acc = rem + m
        m = pulse * np.floor(acc / pulse + 0.5)
        rem = acc - m
    return m, b, r, rem


#: Samples per block of the kernel's passes (its buffers: 30 rows of this, 60 KiB).
_BLOCK = 256


@njit
def _kernel(t_ns, dth, dv, params, noise, on, state, out, errors_only):
    """Per-sample error model (module doc) over N samples.

    ``t_ns`` (N+1,) int64, ``dth``, ``dv`` (N, 3) true increments; ``params`` the
    :data:`PARAMETERS` record; ``noise`` a :class:`_Noise` of PCG64 streams, drawn one
    standard normal per sample and axis, in that order, when the matching field of
    ``on`` is true (:func:`rins_imu_sim.pcg64.standard_normal`); updates the
    :data:`STATE` record ``state`` in place and writes ``out`` (:class:`_Out`; the
    temperature only when ``out.temperature_degc`` has N rows).
    """
    g, a, tc = params[0]["gyro"], params[0]["accel"], params[0]["temperature"]
    b_g, s_g, asym_g = g["bias"], g["scale_factor"], g["asymmetry"]
    tcb_g, tcs_g = g["bias_tc"], g["scale_factor_tc"]
    mis_g, dyn_g, gs_g = g["misalignment"], g["dynamic_misalignment"], g["g_sensitivity"]
    arw, rrw, pulse_g = g["arw"], g["rrw"], g["pulse"]
    gm_sig_g, gm_tau_g = g["gm_sigma"], g["gm_tau"]
    b_a, s_a, asym_a, k2_a = a["bias"], a["scale_factor"], a["asymmetry"], a["quadratic"]
    tcb_a, tcs_a, mis_a = a["bias_tc"], a["scale_factor_tc"], a["misalignment"]
    vrw, pulse_a, gm_sig_a, gm_tau_a = a["vrw"], a["pulse"], a["gm_sigma"], a["gm_tau"]
    amb, rise, tau_w = tc["ambient_degc"], tc["warmup_rise_degc"], tc["warmup_tau_s"]
    amp, period, t_ref = tc["daily_amplitude_degc"], tc["daily_period_s"], tc["reference_degc"]
    n_arw, n_gmg, n_rrw = noise.gyro_arw, noise.gyro_bias_instability, noise.gyro_rrw
    n_vrw, n_gma = noise.accel_vrw, noise.accel_bias_instability
    has_arw, has_gmg, has_rrw = on.gyro_arw, on.gyro_bias_instability, on.gyro_rrw
    has_vrw, has_gma = on.accel_vrw, on.accel_bias_instability
    s = state[0]
    gm_g, rrw_g, gm_a = s["gyro_gm"], s["gyro_rrw"], s["accel_gm"]
    rem_g, rem_a = s["gyro_remainder"], s["accel_remainder"]
    out_g, out_a, temp_out = out.dtheta, out.dv, out.temperature_degc
    want_temp = temp_out.shape[0] == dth.shape[0]    # the stamps' temperature wanted
    w_d = 2.0 * math.pi / period
    rise_tau = rise * tau_w
    amp2 = amp * 2.0
    # The kernel runs block by block in four passes, each a simple loop: 1. interval
    # lengths and temperature (libm), 2. the deterministic errors (no state, no branch:
    # vectorised by LLVM, each lane the same IEEE operations), 3. the normals, 4. the
    # sequential terms and quantization. Every value is formed by the same operations in
    # the same order as one loop would, so the output is the same to the bit.
    # The block's standard normals by stream (rows: gyro GM, RRW, ARW, accel GM, VRW),
    # each stream's in (sample, axis) order, the five PCG64 chains side by side
    z = np.zeros((5, 3 * _BLOCK))
    draw_all = has_gmg and has_rrw and has_arw and has_gma and has_vrw
    # per block of samples: interval length, 1 / dt, temperature offset (rows), and the
    # deterministic part of each axis' error (gyro rows 0-2, accel rows 3-5)
    blk = np.empty((3, _BLOCK))
    x_g = np.empty((3, _BLOCK))      # the block's increments, axis by axis
    x_a = np.empty((3, _BLOCK))
    e_det = np.empty((6, _BLOCK))
    # exp(-t/tau_w) at the interval start; carried from the previous interval end
    # (the same expression of the same time, so chunking cannot change it)
    e0 = math.exp(-(t_ns[0] / NS) / tau_w)
    t1 = t_ns[0] / NS
    dt_prev = -1.0     # for the temperature pass
    dt_last = -1.0     # for the sequential pass
    inv_dt = 0.0
    s_half = 0.0
    w_dt = 0.0
    phi = 0.0
    q = 0.0
    phi_a = 0.0
    q_a = 0.0
    arw_sq = 0.0
    rrw_sq = 0.0
    vrw_sq = 0.0
    sqdt = 0.0
    # the sequential state per axis, carried in registers through the loop
    bg0, bg1, bg2 = gm_g[0], gm_g[1], gm_g[2]
    rg0, rg1, rg2 = rrw_g[0], rrw_g[1], rrw_g[2]
    qg0, qg1, qg2 = rem_g[0], rem_g[1], rem_g[2]
    ba0, ba1, ba2 = gm_a[0], gm_a[1], gm_a[2]
    qa0, qa1, qa2 = rem_a[0], rem_a[1], rem_a[2]
    n = dth.shape[0]
    for k0 in range(0, n, _BLOCK):
        nb = min(_BLOCK, n - k0)
        # 1. interval lengths and temperature (libm exp, sin: sample after sample)
        for kk in range(nb):
            k = k0 + kk
            t0 = t1
            t1 = t_ns[k + 1] / NS
            dt = (t_ns[k + 1] - t_ns[k]) / NS
            if dt != dt_prev:   # uniform stamps: computed once per chunk or rate
                dt_prev = dt
                inv_dt = 1.0 / dt
                s_half = math.sin(0.5 * w_d * dt)
                w_dt = w_d * dt
            # temperature: exact interval mean of the warm-up exponential and the swing
            e1 = math.exp(-t1 / tau_w)
            tmean = amb + rise - rise_tau * (e0 - e1) / dt
            tend = amb + rise * (1.0 - e1)
            e0 = e1
            if amp != 0.0:
                # mean of amp sin(w t) over [t0, t1] = amp (cos(w t0) - cos(w t1)) / (w dt)
                tmean += amp2 * math.sin(0.5 * w_d * (t0 + t1)) * s_half / w_dt
                if want_temp:
                    tend += amp * math.sin(w_d * t1)
            if want_temp:
                temp_out[k] = tend
            blk[0, kk] = dt
            blk[1, kk] = inv_dt
            blk[2, kk] = tmean - t_ref
            for j in range(3):
                x_g[j, kk] = dth[k, j]
                x_a[j, kk] = dv[k, j]
        # 2. the deterministic errors: no state, no branch, sample-wise independent
        for i in range(3):
            # gyro i (eq. 4 and the added terms)
            bi, ci, si, di, hi = b_g[i], tcb_g[i], s_g[i], tcs_g[i], 0.5 * asym_g[i]
            m0, m1, m2 = mis_g[i, 0], mis_g[i, 1], mis_g[i, 2]
            y0, y1, y2 = dyn_g[i, 0], dyn_g[i, 1], dyn_g[i, 2]
            g0, g1, g2 = gs_g[i, 0], gs_g[i, 1], gs_g[i, 2]
            for kk in range(nb):
                dt, inv, d_t = blk[0, kk], blk[1, kk], blk[2, kk]
                x = x_g[i, kk]
                x0, x1, x2 = x_g[0, kk], x_g[1, kk], x_g[2, kk]
                e = (bi + ci * d_t) * dt + (si + di * d_t) * x + hi * abs(x)
                e += m0 * x0 + y0 * abs(x0) * x0 * inv + g0 * x_a[0, kk]
                e += m1 * x1 + y1 * abs(x1) * x1 * inv + g1 * x_a[1, kk]
                e += m2 * x2 + y2 * abs(x2) * x2 * inv + g2 * x_a[2, kk]
                e_det[i, kk] = e
            # accelerometer i (eq. 3 and the added terms)
            bi, ci, si, di, hi = b_a[i], tcb_a[i], s_a[i], tcs_a[i], 0.5 * asym_a[i]
            qi = k2_a[i]
            m0, m1, m2 = mis_a[i, 0], mis_a[i, 1], mis_a[i, 2]
            for kk in range(nb):
                dt, inv, d_t = blk[0, kk], blk[1, kk], blk[2, kk]
                x = x_a[i, kk]
                e = (bi + ci * d_t) * dt + (si + di * d_t) * x + hi * abs(x) + qi * x * x * inv
                e += m0 * x_a[0, kk]
                e += m1 * x_a[1, kk]
                e += m2 * x_a[2, kk]
                e_det[3 + i, kk] = e
        # 3. the normals, sample after sample (numpy's order per stream)
        if draw_all:    # navgrade: no branch per draw
            for j in range(3 * nb):
                z[0, j] = standard_normal(n_gmg)
                z[1, j] = standard_normal(n_rrw)
                z[2, j] = standard_normal(n_arw)
                z[3, j] = standard_normal(n_gma)
                z[4, j] = standard_normal(n_vrw)
        else:
            for j in range(3 * nb):
                if has_gmg:
                    z[0, j] = standard_normal(n_gmg)
                if has_rrw:
                    z[1, j] = standard_normal(n_rrw)
                if has_arw:
                    z[2, j] = standard_normal(n_arw)
                if has_gma:
                    z[3, j] = standard_normal(n_gma)
                if has_vrw:
                    z[4, j] = standard_normal(n_vrw)
        # 4. noise and quantization: sample after sample
        for kk in range(nb):
            k = k0 + kk
            dt = blk[0, kk]
            if dt != dt_last:
                dt_last = dt
                sqdt = math.sqrt(dt)
                phi = math.exp(-dt / gm_tau_g)
                q = gm_sig_g * math.sqrt(-math.expm1(-2.0 * dt / gm_tau_g))
                phi_a = math.exp(-dt / gm_tau_a)
                q_a = gm_sig_a * math.sqrt(-math.expm1(-2.0 * dt / gm_tau_a))
                arw_sq = arw * sqdt
                rrw_sq = rrw * sqdt
                vrw_sq = vrw * sqdt
            j = 3 * kk
            o, bg0, rg0, qg0 = _sequential(e_det[0, kk], dth[k, 0], dt, bg0, rg0, qg0, z[0, j],
                                           z[1, j], z[2, j], phi, q, rrw_sq, arw_sq, pulse_g,
                                           has_gmg, has_rrw, has_arw, errors_only)
            out_g[k, 0] = o
            o, bg1, rg1, qg1 = _sequential(e_det[1, kk], dth[k, 1], dt, bg1, rg1, qg1, z[0, j + 1],
                                           z[1, j + 1], z[2, j + 1], phi, q, rrw_sq, arw_sq,
                                           pulse_g, has_gmg, has_rrw, has_arw, errors_only)
            out_g[k, 1] = o
            o, bg2, rg2, qg2 = _sequential(e_det[2, kk], dth[k, 2], dt, bg2, rg2, qg2, z[0, j + 2],
                                           z[1, j + 2], z[2, j + 2], phi, q, rrw_sq, arw_sq,
                                           pulse_g, has_gmg, has_rrw, has_arw, errors_only)
            out_g[k, 2] = o
            o, ba0, _, qa0 = _sequential(e_det[3, kk], dv[k, 0], dt, ba0, 0.0, qa0, z[3, j], 0.0,
                                         z[4, j], phi_a, q_a, 0.0, vrw_sq, pulse_a, has_gma,
                                         False, has_vrw, errors_only)
            out_a[k, 0] = o
            o, ba1, _, qa1 = _sequential(e_det[4, kk], dv[k, 1], dt, ba1, 0.0, qa1, z[3, j + 1],
                                         0.0, z[4, j + 1], phi_a, q_a, 0.0, vrw_sq, pulse_a,
                                         has_gma, False, has_vrw, errors_only)
            out_a[k, 1] = o
            o, ba2, _, qa2 = _sequential(e_det[5, kk], dv[k, 2], dt, ba2, 0.0, qa2, z[3, j + 2],
                                         0.0, z[4, j + 2], phi_a, q_a, 0.0, vrw_sq, pulse_a,
                                         has_gma, False, has_vrw, errors_only)
            out_a[k, 2] = o
    gm_g[0], gm_g[1], gm_g[2] = bg0, bg1, bg2
    rrw_g[0], rrw_g[1], rrw_g[2] = rg0, rg1, rg2
    rem_g[0], rem_g[1], rem_g[2] = qg0, qg1, qg2
    gm_a[0], gm_a[1], gm_a[2] = ba0, ba1, ba2
    rem_a[0], rem_a[1], rem_a[2] = qa0, qa1, qa2


__all__ = ["ImuModel", "resolve_constants", "temperature_degc", "STREAMS", "CONSTANT_TERMS"]
