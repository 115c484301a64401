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
the interpreted code is the reference).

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
from typing import Any

import numpy as np
import yaml
from numpy.typing import ArrayLike, NDArray

from rins_common.config import MISALIGNMENT_KEYS, misalignment_matrix
from rins_common.jit import njit
from rins_common.units import (
    ARCSEC,
    DEG_H,
    DEG_H_RTH,
    DEG_RTH,
    DEG_S,
    G0,
    MM_S,
    NS,
    PPM,
    UG,
    UG_RTHZ,
)

from .config import AccelConfig, GyroConfig, ImuConfig, TemperatureConfig

#: Child index of each generator under ``SeedSequence(imu.seed)`` (never renumber:
#: the same seed must keep giving the same run).
STREAMS: dict[str, int] = {
    "constants": 0, "gyro_arw": 1, "gyro_bias_instability": 2, "gyro_rrw": 3,
    "accel_vrw": 4, "accel_bias_instability": 5,
}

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
        g, a = self.effective.gyro, self.effective.accel
        # sequential state: [gyro GM (3), gyro RRW (3), accel GM (3)], remainders, last t
        self._gm_g = np.zeros(3)
        self._gm_a = np.zeros(3)
        if g.bias_instability_deg_h > 0:   # stationary start
            self._gm_g = self._rng["gyro_bias_instability"].standard_normal(3) * self._p["gm_sigma_g"]
        if a.bias_instability_ug > 0:
            self._gm_a = self._rng["accel_bias_instability"].standard_normal(3) * self._p["gm_sigma_a"]
        self._rrw_g = np.zeros(3)
        self._rem_g = np.zeros(3)
        self._rem_a = np.zeros(3)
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
        return self._p["arw"] ** 2, self._p["vrw"] ** 2

    # -- the measurement ----------------------------------------------------------------
    def measure(self, t_ns: ArrayLike, dtheta_true: ArrayLike, dv_true: ArrayLike,
                errors_only: bool = False) -> tuple[NDArray, NDArray, NDArray]:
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
        p = self._p
        noise = {name: (rng.standard_normal((n, 3)) if p["on_" + name] else _EMPTY)
                 for name, rng in self._rng.items()}
        out_g = np.empty((n, 3))
        out_a = np.empty((n, 3))
        temp = np.empty(n)
        _kernel(t, dth, dv, p["vec"], p["mat"], p["temp"], p["scalars"],
                noise["gyro_arw"], noise["gyro_bias_instability"], noise["gyro_rrw"],
                noise["accel_vrw"], noise["accel_bias_instability"],
                self._gm_g, self._rrw_g, self._gm_a, self._rem_g, self._rem_a,
                out_g, out_a, temp, errors_only)
        self._t_last = int(t[-1])
        return out_g, out_a, temp


_EMPTY = np.zeros((0, 3))

# rows of the (R, 3) parameter vector block
_V = {name: i for i, name in enumerate((
    "b_g", "s_g", "asym_g", "tcb_g", "tcs_g",
    "b_a", "s_a", "asym_a", "k2_a", "tcb_a", "tcs_a"))}
# (M, 3, 3) parameter matrices
_M = {name: i for i, name in enumerate(("mis_g", "dyn_g", "gsens_g", "mis_a"))}
# scalars
_S = {name: i for i, name in enumerate((
    "arw", "gm_sigma_g", "gm_tau_g", "rrw", "pulse_g",
    "vrw", "gm_sigma_a", "gm_tau_a", "pulse_a"))}


def _parameters(cfg: ImuConfig) -> dict[str, Any]:
    """SI parameter arrays for the kernel, from the resolved config."""
    g: GyroConfig = cfg.gyro
    a: AccelConfig = cfg.accel
    tc = cfg.temperature
    vec = np.zeros((len(_V), 3))
    vec[_V["b_g"]] = np.asarray(g.bias_deg_h) * DEG_H
    vec[_V["s_g"]] = np.asarray(g.scale_factor_ppm) * PPM
    vec[_V["asym_g"]] = np.asarray(g.scale_factor_asymmetry_ppm) * PPM
    vec[_V["tcb_g"]] = np.asarray(g.bias_tc_deg_h_per_degc) * DEG_H
    vec[_V["tcs_g"]] = np.asarray(g.scale_factor_tc_ppm_per_degc) * PPM
    vec[_V["b_a"]] = np.asarray(a.bias_ug) * UG
    vec[_V["s_a"]] = np.asarray(a.scale_factor_ppm) * PPM
    vec[_V["asym_a"]] = np.asarray(a.scale_factor_asymmetry_ppm) * PPM
    vec[_V["k2_a"]] = np.asarray(a.quadratic_ug_per_g2) * (UG / (G0 * G0))
    vec[_V["tcb_a"]] = np.asarray(a.bias_tc_ug_per_degc) * UG
    vec[_V["tcs_a"]] = np.asarray(a.scale_factor_tc_ppm_per_degc) * PPM
    mat = np.zeros((len(_M), 3, 3))
    mat[_M["mis_g"]] = misalignment_matrix(g.misalignment_arcsec, ARCSEC)
    mat[_M["dyn_g"]] = misalignment_matrix(g.dynamic_misalignment_arcsec_per_deg_s,
                                           ARCSEC / DEG_S)
    gs = misalignment_matrix(g.g_sensitivity_cross_deg_h_per_g, DEG_H / G0)
    gs[np.diag_indices(3)] = np.asarray(g.g_sensitivity_deg_h_per_g) * (DEG_H / G0)
    mat[_M["gsens_g"]] = gs
    mat[_M["mis_a"]] = misalignment_matrix(a.misalignment_arcsec, ARCSEC)
    sc = np.zeros(len(_S))
    sc[_S["arw"]] = g.arw_deg_rth * DEG_RTH
    sc[_S["gm_sigma_g"]] = g.bias_instability_deg_h * DEG_H
    sc[_S["gm_tau_g"]] = g.bias_instability_tau_s
    sc[_S["rrw"]] = g.rrw_deg_h_rth * DEG_H_RTH
    sc[_S["pulse_g"]] = g.pulse_weight_arcsec * ARCSEC
    sc[_S["vrw"]] = a.vrw_ug_rthz * UG_RTHZ
    sc[_S["gm_sigma_a"]] = a.bias_instability_ug * UG
    sc[_S["gm_tau_a"]] = a.bias_instability_tau_s
    sc[_S["pulse_a"]] = a.pulse_weight_mm_s * MM_S
    temp = np.array([tc.ambient_degc, tc.warmup_rise_degc, tc.warmup_tau_s,
                     tc.daily_amplitude_degc, tc.daily_period_s, tc.reference_degc])
    return {
        "vec": vec, "mat": mat, "scalars": sc, "temp": temp,
        "arw": sc[_S["arw"]], "vrw": sc[_S["vrw"]],
        "gm_sigma_g": sc[_S["gm_sigma_g"]], "gm_sigma_a": sc[_S["gm_sigma_a"]],
        "on_gyro_arw": sc[_S["arw"]] > 0, "on_gyro_bias_instability": sc[_S["gm_sigma_g"]] > 0,
        "on_gyro_rrw": sc[_S["rrw"]] > 0, "on_accel_vrw": sc[_S["vrw"]] > 0,
        "on_accel_bias_instability": sc[_S["gm_sigma_a"]] > 0,
    }


@njit
def _kernel(t_ns, dth, dv, vec, mat, temp, sc, n_arw, n_gmg, n_rrw, n_vrw, n_gma,
            gm_g, rrw_g, gm_a, rem_g, rem_a, out_g, out_a, temp_out, errors_only):
    """Per-sample error model (module doc); updates the state arrays in place."""
    b_g, s_g, asym_g, tcb_g, tcs_g = vec[0], vec[1], vec[2], vec[3], vec[4]
    b_a, s_a, asym_a, k2_a, tcb_a, tcs_a = vec[5], vec[6], vec[7], vec[8], vec[9], vec[10]
    mis_g, dyn_g, gs_g, mis_a = mat[0], mat[1], mat[2], mat[3]
    arw, gm_sig_g, gm_tau_g, rrw, pulse_g = sc[0], sc[1], sc[2], sc[3], sc[4]
    vrw, gm_sig_a, gm_tau_a, pulse_a = sc[5], sc[6], sc[7], sc[8]
    amb, rise, tau_w, amp, period, t_ref = temp[0], temp[1], temp[2], temp[3], temp[4], temp[5]
    w_d = 2.0 * math.pi / period
    # exp(-t/tau_w) at the interval start; carried from the previous interval end
    # (the same expression of the same time, so chunking cannot change it)
    e0 = math.exp(-(t_ns[0] / 1e9) / tau_w)
    dt_prev = -1.0
    has_arw = n_arw.shape[0] > 0
    has_gmg = n_gmg.shape[0] > 0
    has_rrw = n_rrw.shape[0] > 0
    has_vrw = n_vrw.shape[0] > 0
    has_gma = n_gma.shape[0] > 0
    phi = 0.0
    q = 0.0
    phi_a = 0.0
    q_a = 0.0
    sqdt = 0.0
    inv_dt = 0.0
    for k in range(dth.shape[0]):
        t0 = t_ns[k] / 1e9
        t1 = t_ns[k + 1] / 1e9
        dt = (t_ns[k + 1] - t_ns[k]) / 1e9
        # temperature: exact interval mean of the warm-up exponential and the swing
        e1 = math.exp(-t1 / tau_w)
        tmean = amb + rise - rise * tau_w * (e0 - e1) / dt
        tend = amb + rise * (1.0 - e1)
        e0 = e1
        if amp != 0.0:
            # mean of amp sin(w t) over [t0, t1] = amp (cos(w t0) - cos(w t1)) / (w dt)
            tmean += amp * 2.0 * math.sin(0.5 * w_d * (t0 + t1)) * math.sin(0.5 * w_d * dt) \
                / (w_d * dt)
            tend += amp * math.sin(w_d * t1)
        temp_out[k] = tend
        d_t = tmean - t_ref
        if dt != dt_prev:   # uniform stamps: computed once per chunk or rate
            dt_prev = dt
            sqdt = math.sqrt(dt)
            inv_dt = 1.0 / dt
            phi = math.exp(-dt / gm_tau_g)
            q = gm_sig_g * math.sqrt(-math.expm1(-2.0 * dt / gm_tau_g))
            phi_a = math.exp(-dt / gm_tau_a)
            q_a = gm_sig_a * math.sqrt(-math.expm1(-2.0 * dt / gm_tau_a))
        for i in range(3):
            # gyro i (eq. 4 and the added terms)
            x = dth[k, i]
            e = (b_g[i] + tcb_g[i] * d_t) * dt + (s_g[i] + tcs_g[i] * d_t) * x \
                + 0.5 * asym_g[i] * abs(x)
            for j in range(3):
                yj = dth[k, j]
                e += mis_g[i, j] * yj + dyn_g[i, j] * abs(yj) * yj * inv_dt + gs_g[i, j] * dv[k, j]
            if has_gmg:
                b0 = gm_g[i]
                b1 = phi * b0 + q * n_gmg[k, i]
                gm_g[i] = b1
                e += 0.5 * (b0 + b1) * dt
            if has_rrw:
                r0 = rrw_g[i]
                r1 = r0 + rrw * sqdt * n_rrw[k, i]
                rrw_g[i] = r1
                e += 0.5 * (r0 + r1) * dt
            if has_arw:
                e += arw * sqdt * n_arw[k, i]
            if errors_only:
                out_g[k, i] = e
            else:
                m = x + e
                if pulse_g > 0.0:
                    # RLG counts: whole pulses out, the fraction carried (never accumulates)
                    acc = rem_g[i] + m
                    m = pulse_g * math.floor(acc / pulse_g + 0.5)
                    rem_g[i] = acc - m
                out_g[k, i] = m
            # accelerometer i (eq. 3 and the added terms)
            x = dv[k, i]
            e = (b_a[i] + tcb_a[i] * d_t) * dt + (s_a[i] + tcs_a[i] * d_t) * x \
                + 0.5 * asym_a[i] * abs(x) + k2_a[i] * x * x * inv_dt
            for j in range(3):
                e += mis_a[i, j] * dv[k, j]
            if has_gma:
                b0 = gm_a[i]
                b1 = phi_a * b0 + q_a * n_gma[k, i]
                gm_a[i] = b1
                e += 0.5 * (b0 + b1) * dt
            if has_vrw:
                e += vrw * sqdt * n_vrw[k, i]
            if errors_only:
                out_a[k, i] = e
            else:
                m = x + e
                if pulse_a > 0.0:
                    acc = rem_a[i] + m
                    m = pulse_a * math.floor(acc / pulse_a + 0.5)
                    rem_a[i] = acc - m
                out_a[k, i] = m


__all__ = ["ImuModel", "resolve_constants", "temperature_degc", "STREAMS", "CONSTANT_TERMS"]
