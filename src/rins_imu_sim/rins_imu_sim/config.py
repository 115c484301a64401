"""Scenario keys of the IMU emulator (``imu.*``) and their validated dataclass (ROS-free).

Every error term of the gyro and accelerometer models (Kim et al. 2018, eqs. 3-4,
plus the terms a real RLG/accelerometer IMU has) is a key with its unit in the
name. Values stay in these user units in :class:`ImuConfig`; the model
(:mod:`rins_imu_sim.model`) converts them to SI with :mod:`rins_common.units`.

Random constants
----------------
Bias, scale factor and misalignment are *random constants*: the value in effect is
the given value plus, when the matching ``*_sigma_*`` key is nonzero, a draw of
``sigma * N(0, 1)`` per axis from a generator seeded by ``imu.seed``. The values in
effect are published once, latched, on ``/rins/imu/error_model``.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, replace
from typing import Any

from rins_common.config import MISALIGNMENT_KEYS, Key, Section, parse
from rins_common.units import ARCSEC, DEG_H, DEG_H_RTH, DEG_RTH, MM_S, UG, UG_RTHZ

_ZERO3 = (0.0, 0.0, 0.0)


def _mis() -> dict[str, float]:
    return dict.fromkeys(MISALIGNMENT_KEYS, 0.0)


GYRO = Section("gyro", (
    Key("bias_deg_h", list(_ZERO3), "constant gyro bias B^g [x, y, z] (eq. 4) [deg/h]",
        kind="vec3", lo=-1000.0, hi=1000.0),
    Key("bias_sigma_deg_h", 0.0, "1-sigma of a random-constant bias added per axis, drawn "
        "from imu.seed [deg/h]", lo=0.0, hi=1000.0),
    Key("scale_factor_ppm", list(_ZERO3), "gyro scale-factor error k_s^g [x, y, z] (eq. 4) "
        "[ppm]", kind="vec3", lo=-1e5, hi=1e5),
    Key("scale_factor_sigma_ppm", 0.0, "1-sigma of a random-constant scale-factor error "
        "added per axis [ppm]", lo=0.0, hi=1e5),
    Key("scale_factor_asymmetry_ppm", list(_ZERO3), "scale-factor asymmetry [x, y, z]: "
        "positive rates see SF + a/2, negative SF - a/2 [ppm]", kind="vec3", lo=-1e5, hi=1e5),
    Key("misalignment_arcsec", {}, "gyro misalignment Gsf_ij (eq. 4): gyro i reads an extra "
        "Gsf_ij * omega_j [arcsec]", kind="misalign", lo=-36000.0, hi=36000.0),
    Key("misalignment_sigma_arcsec", 0.0, "1-sigma of a random-constant misalignment added "
        "to each of the six terms [arcsec]", lo=0.0, hi=36000.0),
    Key("dynamic_misalignment_arcsec_per_deg_s", {}, "dither-flexure dynamic misalignment "
        "D_ij: gyro i reads an extra D_ij |omega_j| omega_j [arcsec per deg/s]",
        kind="misalign", lo=-3600.0, hi=3600.0),
    Key("g_sensitivity_deg_h_per_g", list(_ZERO3), "g-sensitive bias along the input axis "
        "[x, y, z]: gyro i reads an extra G_ii f_i [deg/h per g]", kind="vec3",
        lo=-100.0, hi=100.0),
    Key("g_sensitivity_cross_deg_h_per_g", {}, "cross-axis g-sensitive bias G_ij: gyro i "
        "reads an extra G_ij f_j [deg/h per g]", kind="misalign", lo=-100.0, hi=100.0),
    Key("arw_deg_rth", 0.0, "angle random walk (white rate noise w^g, eq. 4) [deg/sqrt(h)]",
        lo=0.0, hi=100.0),
    Key("bias_instability_deg_h", 0.0, "bias instability: 1-sigma of a first-order "
        "Gauss-Markov bias [deg/h]", lo=0.0, hi=1000.0),
    Key("bias_instability_tau_s", 3600.0, "correlation time of the Gauss-Markov bias [s]",
        lo=0.0, lo_open=True, hi=1e9),
    Key("rrw_deg_h_rth", 0.0, "rate random walk [deg/h/sqrt(h)]", lo=0.0, hi=1000.0),
    Key("bias_tc_deg_h_per_degc", list(_ZERO3), "bias temperature coefficient [x, y, z] "
        "about imu.temperature.reference_degc [deg/h per degC]", kind="vec3",
        lo=-100.0, hi=100.0),
    Key("scale_factor_tc_ppm_per_degc", list(_ZERO3), "scale-factor temperature coefficient "
        "[x, y, z] [ppm per degC]", kind="vec3", lo=-1e4, hi=1e4),
    Key("pulse_weight_arcsec", 0.0, "output quantization: angle per RLG count (remainder "
        "carried); 0 = no quantization [arcsec]", lo=0.0, hi=3600.0),
), doc="Ring-laser gyros: the paper's eq. 4 and the further RLG error terms.")

ACCEL = Section("accel", (
    Key("bias_ug", list(_ZERO3), "constant accelerometer bias B^a [x, y, z] (eq. 3) [ug]",
        kind="vec3", lo=-1e5, hi=1e5),
    Key("bias_sigma_ug", 0.0, "1-sigma of a random-constant bias added per axis [ug]",
        lo=0.0, hi=1e5),
    Key("scale_factor_ppm", list(_ZERO3), "accelerometer scale-factor error k_s^a [x, y, z] "
        "(eq. 3) [ppm]", kind="vec3", lo=-1e5, hi=1e5),
    Key("scale_factor_sigma_ppm", 0.0, "1-sigma of a random-constant scale-factor error "
        "added per axis [ppm]", lo=0.0, hi=1e5),
    Key("scale_factor_asymmetry_ppm", list(_ZERO3), "scale-factor asymmetry [x, y, z]: "
        "positive inputs see SF + a/2, negative SF - a/2 [ppm]", kind="vec3", lo=-1e5, hi=1e5),
    Key("quadratic_ug_per_g2", list(_ZERO3), "second-order (quadratic) coefficient K2 "
        "[x, y, z]: accelerometer i reads an extra K2_i f_i^2 [ug per g^2]", kind="vec3",
        lo=-1e5, hi=1e5),
    Key("misalignment_arcsec", {}, "accelerometer misalignment Asf_ij (eq. 3): "
        "accelerometer i reads an extra Asf_ij * f_j [arcsec]", kind="misalign",
        lo=-36000.0, hi=36000.0),
    Key("misalignment_sigma_arcsec", 0.0, "1-sigma of a random-constant misalignment added "
        "to each of the six terms [arcsec]", lo=0.0, hi=36000.0),
    Key("vrw_ug_rthz", 0.0, "velocity random walk (white acceleration noise w^a, eq. 3) "
        "[ug/sqrt(Hz)]", lo=0.0, hi=1e5),
    Key("bias_instability_ug", 0.0, "bias instability: 1-sigma of a first-order "
        "Gauss-Markov bias [ug]", lo=0.0, hi=1e5),
    Key("bias_instability_tau_s", 3600.0, "correlation time of the Gauss-Markov bias [s]",
        lo=0.0, lo_open=True, hi=1e9),
    Key("bias_tc_ug_per_degc", list(_ZERO3), "bias temperature coefficient [x, y, z] about "
        "imu.temperature.reference_degc [ug per degC]", kind="vec3", lo=-1e4, hi=1e4),
    Key("scale_factor_tc_ppm_per_degc", list(_ZERO3), "scale-factor temperature coefficient "
        "[x, y, z] [ppm per degC]", kind="vec3", lo=-1e4, hi=1e4),
    Key("pulse_weight_mm_s", 0.0, "output quantization: velocity per accelerometer pulse "
        "(remainder carried); 0 = no quantization [mm/s]", lo=0.0, hi=1000.0),
    *(Key(f"position_{a}_m", list(_ZERO3), f"size effect: position of the {a} accelerometer "
          "relative to imu.lever_arm_m, IMU block axes [x, y, z]; it feels the lever-arm "
          "terms of its own point (docs/imu.md, Size effect) [m]", kind="vec3", lo=-1.0, hi=1.0)
      for a in "xyz"),
), doc="Accelerometers: the paper's eq. 3 and the further error terms.")

TEMPERATURE = Section("temperature", (
    Key("ambient_degc", 20.0, "ambient temperature at switch-on [degC]", lo=-60.0, hi=100.0),
    Key("warmup_rise_degc", 0.0, "self-heating rise of the IMU block above ambient, reached "
        "exponentially [degC]", lo=-50.0, hi=100.0),
    Key("warmup_tau_s", 1800.0, "time constant of the warm-up exponential [s]", lo=0.0,
        lo_open=True, hi=1e7),
    Key("daily_amplitude_degc", 0.0, "amplitude of a sinusoidal ambient variation [degC]",
        lo=0.0, hi=50.0),
    Key("daily_period_s", 86400.0, "period of the ambient variation [s]", lo=0.0,
        lo_open=True, hi=1e8),
    Key("reference_degc", 20.0, "calibration temperature: the temperature coefficients act "
        "on T - reference [degC]", lo=-60.0, hi=150.0),
), doc="IMU block temperature: ambient plus a warm-up exponential (plus a daily swing).")

SECTION = Section("imu", (
    Key("rate_hz", 100.0, "IMU sample rate [Hz]", lo=1.0, hi=2000.0),
    Key("seed", 0, "seed of every random draw of the IMU (noise and random constants)",
        kind="int", lo=0, hi=2**63 - 1),
    Key("lever_arm_m", list(_ZERO3), "position of the accelerometers relative to the gimbal's "
        "rotation centre, IMU block axes [x, y, z] [m]", kind="vec3", lo=-10.0, hi=10.0),
    Key("mounting_misalignment_arcsec", list(_ZERO3), "mounting misalignment of the IMU block "
        "on the inner gimbal, a small rotation vector [x, y, z] (block -> inner gimbal); x, y "
        "are the non-orthogonality of the inner axis to the block (rins_kinematics."
        "installation, docs/gimbal.md) [arcsec]", kind="vec3", lo=-3600.0, hi=3600.0),
    GYRO,
    ACCEL,
    TEMPERATURE,
), doc="The virtual RLG/accelerometer IMU: sample rate, seed and error models.")


@dataclass(frozen=True)
class GyroConfig:
    """Validated ``imu.gyro.*`` keys (units in the names, see :data:`GYRO`)."""

    bias_deg_h: tuple[float, float, float] = _ZERO3
    bias_sigma_deg_h: float = 0.0
    scale_factor_ppm: tuple[float, float, float] = _ZERO3
    scale_factor_sigma_ppm: float = 0.0
    scale_factor_asymmetry_ppm: tuple[float, float, float] = _ZERO3
    misalignment_arcsec: Mapping[str, float] = field(default_factory=_mis)
    misalignment_sigma_arcsec: float = 0.0
    dynamic_misalignment_arcsec_per_deg_s: Mapping[str, float] = field(default_factory=_mis)
    g_sensitivity_deg_h_per_g: tuple[float, float, float] = _ZERO3
    g_sensitivity_cross_deg_h_per_g: Mapping[str, float] = field(default_factory=_mis)
    arw_deg_rth: float = 0.0
    bias_instability_deg_h: float = 0.0
    bias_instability_tau_s: float = 3600.0
    rrw_deg_h_rth: float = 0.0
    bias_tc_deg_h_per_degc: tuple[float, float, float] = _ZERO3
    scale_factor_tc_ppm_per_degc: tuple[float, float, float] = _ZERO3
    pulse_weight_arcsec: float = 0.0


@dataclass(frozen=True)
class AccelConfig:
    """Validated ``imu.accel.*`` keys (units in the names, see :data:`ACCEL`)."""

    bias_ug: tuple[float, float, float] = _ZERO3
    bias_sigma_ug: float = 0.0
    scale_factor_ppm: tuple[float, float, float] = _ZERO3
    scale_factor_sigma_ppm: float = 0.0
    scale_factor_asymmetry_ppm: tuple[float, float, float] = _ZERO3
    quadratic_ug_per_g2: tuple[float, float, float] = _ZERO3
    misalignment_arcsec: Mapping[str, float] = field(default_factory=_mis)
    misalignment_sigma_arcsec: float = 0.0
    vrw_ug_rthz: float = 0.0
    bias_instability_ug: float = 0.0
    bias_instability_tau_s: float = 3600.0
    bias_tc_ug_per_degc: tuple[float, float, float] = _ZERO3
    scale_factor_tc_ppm_per_degc: tuple[float, float, float] = _ZERO3
    pulse_weight_mm_s: float = 0.0
    position_x_m: tuple[float, float, float] = _ZERO3
    position_y_m: tuple[float, float, float] = _ZERO3
    position_z_m: tuple[float, float, float] = _ZERO3

    @property
    def size_effect_m(self) -> tuple[tuple[float, float, float], ...]:
        """Rows ``position_{x,y,z}_m``: each accelerometer's position relative to
        ``imu.lever_arm_m`` (3, 3) [m, block axes] (zero: no size effect)."""
        return (tuple(self.position_x_m), tuple(self.position_y_m), tuple(self.position_z_m))


@dataclass(frozen=True)
class TemperatureConfig:
    """Validated ``imu.temperature.*`` keys (see :data:`TEMPERATURE`)."""

    ambient_degc: float = 20.0
    warmup_rise_degc: float = 0.0
    warmup_tau_s: float = 1800.0
    daily_amplitude_degc: float = 0.0
    daily_period_s: float = 86400.0
    reference_degc: float = 20.0


@dataclass(frozen=True)
class ImuConfig:
    """Validated IMU configuration (``imu.*``): what :class:`~rins_imu_sim.model.ImuModel`
    and the node consume."""

    rate_hz: float = 100.0
    seed: int = 0
    lever_arm_m: tuple[float, float, float] = _ZERO3
    mounting_misalignment_arcsec: tuple[float, float, float] = _ZERO3
    gyro: GyroConfig = field(default_factory=GyroConfig)
    accel: AccelConfig = field(default_factory=AccelConfig)
    temperature: TemperatureConfig = field(default_factory=TemperatureConfig)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | None, prefix: str = "imu") -> ImuConfig:
        """Validated config from the ``imu`` section of a scenario (or ROS parameters).

        Raises
        ------
        rins_common.errors.UserError
            A key that does not exist, or a value out of its range (the message names
            the dotted key, the value and what is allowed).
        """
        v = parse(SECTION, data, prefix)
        return cls(rate_hz=v["rate_hz"], seed=v["seed"], lever_arm_m=v["lever_arm_m"],
                   mounting_misalignment_arcsec=v["mounting_misalignment_arcsec"],
                   gyro=GyroConfig(**v["gyro"]),
                   accel=AccelConfig(**v["accel"]),
                   temperature=TemperatureConfig(**v["temperature"]))

    def to_dict(self) -> dict[str, Any]:
        """Plain nested dict with the scenario's key names (YAML-ready: lists, floats)."""
        return _plain(asdict(self))


# --------------------------------------------------------------------------- noise terms
#: :attr:`NoiseTerm.process`: white noise on the rate / specific force (ARW, VRW).
WHITE = "white"
#: First-order Gauss-Markov bias (bias instability).
GAUSS_MARKOV = "gauss_markov"
#: Random walk of the bias (rate random walk).
RANDOM_WALK = "random_walk"
#: Output quantization (pulse weight, remainder carried).
QUANTIZATION = "quantization"


@dataclass(frozen=True)
class NoiseTerm:
    """One time-varying stochastic error of a sensor, as the sensor specification states it.

    The one list of these, :data:`NOISE_TERMS`, is what the simulator draws its noise
    streams for (``rins_imu_sim.model.STREAMS``), what :func:`without_noise` switches off
    for the deterministic part of the errors, and what the analytic model's covariance
    tracker propagates.

    Attributes
    ----------
    name : str
        Name of the term and of its random generator.
    sensor : {"gyro", "accel"}
        Section of ``imu`` that holds its keys.
    key : str
        Key of its size (0: the term is off), in its own unit.
    unit : float
        SI value of one unit of ``key`` (:mod:`rins_common.units`).
    process : str
        :data:`WHITE`, :data:`GAUSS_MARKOV`, :data:`RANDOM_WALK` or :data:`QUANTIZATION`.
    label : str
        The term in words (messages).
    stream : int or None
        Child index of its generator under ``SeedSequence(imu.seed)``; never renumber
        (the same seed must keep giving the same run). None: it draws nothing.
    tau_key : str or None
        Key of the correlation time [s] of a Gauss-Markov term.
    """

    name: str
    sensor: str
    key: str
    unit: float
    process: str
    label: str
    stream: int | None
    tau_key: str | None = None

    def value(self, imu: ImuConfig) -> float:
        """Its size in ``imu``, in the key's unit."""
        return float(getattr(getattr(imu, self.sensor), self.key))

    def si(self, imu: ImuConfig) -> float:
        """Its size in ``imu``, SI (rad/sqrt(s), rad/s, rad/s/sqrt(s), rad; m/s/sqrt(s),
        m/s^2, m/s)."""
        return self.value(imu) * self.unit

    def tau_s(self, imu: ImuConfig) -> float:
        """Correlation time [s] of a Gauss-Markov term."""
        if self.tau_key is None:
            raise ValueError(f"{self.name} has no correlation time")
        return float(getattr(getattr(imu, self.sensor), self.tau_key))


#: Every time-varying stochastic error term of the IMU (the random constants, drawn once,
#: are ``rins_imu_sim.model.CONSTANT_TERMS``).
NOISE_TERMS: tuple[NoiseTerm, ...] = (
    NoiseTerm("gyro_arw", "gyro", "arw_deg_rth", DEG_RTH, WHITE, "gyro angle random walk", 1),
    NoiseTerm("gyro_bias_instability", "gyro", "bias_instability_deg_h", DEG_H, GAUSS_MARKOV,
              "gyro bias instability", 2, "bias_instability_tau_s"),
    NoiseTerm("gyro_rrw", "gyro", "rrw_deg_h_rth", DEG_H_RTH, RANDOM_WALK,
              "gyro rate random walk", 3),
    NoiseTerm("gyro_quantization", "gyro", "pulse_weight_arcsec", ARCSEC, QUANTIZATION,
              "gyro output quantization", None),
    NoiseTerm("accel_vrw", "accel", "vrw_ug_rthz", UG_RTHZ, WHITE,
              "accelerometer velocity random walk", 4),
    NoiseTerm("accel_bias_instability", "accel", "bias_instability_ug", UG, GAUSS_MARKOV,
              "accelerometer bias instability", 5, "bias_instability_tau_s"),
    NoiseTerm("accel_quantization", "accel", "pulse_weight_mm_s", MM_S, QUANTIZATION,
              "accelerometer output quantization", None),
)


def without_noise(imu: ImuConfig) -> ImuConfig:
    """``imu`` with every :data:`NOISE_TERMS` term off (its size 0), all else unchanged."""
    parts = {"gyro": {}, "accel": {}}
    for term in NOISE_TERMS:
        parts[term.sensor][term.key] = 0.0
    return replace(imu, gyro=replace(imu.gyro, **parts["gyro"]),
                   accel=replace(imu.accel, **parts["accel"]))


def _plain(obj: Any) -> Any:
    if isinstance(obj, Mapping):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    return obj


__all__ = ["SECTION", "GYRO", "ACCEL", "TEMPERATURE", "ImuConfig", "GyroConfig", "AccelConfig",
           "TemperatureConfig", "NoiseTerm", "NOISE_TERMS", "without_noise", "WHITE",
           "GAUSS_MARKOV", "RANDOM_WALK", "QUANTIZATION"]
