"""Scenario keys of the turntable (``turntable.*``, ROS-free) and what they select.

The keys are declared once here (:data:`SECTION`): they validate scenario YAML and
``--set`` values, declare the turntable node's ROS parameters (same dotted names,
``turntable.sequence`` ...) and generate the README's key table.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from rins_common.config import Key, Section, parse
from rins_common.errors import UserError
from rins_common.units import ARCSEC, DEG, PERCENT
from rins_kinematics import installation as _installation
from rins_kinematics import schedule as _schedule
from rins_kinematics import servo as _servo

from .encoder import EncoderModel, JointErrors


def _joint_section(name: str, what: str) -> Section:
    """Keys of one joint's encoder angle errors (:class:`rins_turntable.encoder.JointErrors`)."""
    return Section(name, (
        Key("scale_ppm", 0.0, "scale error of the reported joint angle [ppm]", lo=-1e5, hi=1e5),
        Key("harmonic1_arcsec", 0.0, "once-per-revolution angle error amplitude [arcsec]",
            lo=0.0, hi=3600.0),
        Key("harmonic1_phase_deg", 0.0, "phase of the once-per-revolution error [deg]",
            lo=-360.0, hi=360.0),
        Key("harmonic2_arcsec", 0.0, "twice-per-revolution angle error amplitude [arcsec]",
            lo=0.0, hi=3600.0),
        Key("harmonic2_phase_deg", 0.0, "phase of the twice-per-revolution error [deg]",
            lo=-360.0, hi=360.0),
        Key("noise_arcsec", 0.0, "white reading noise, 1-sigma [arcsec]", lo=0.0, hi=3600.0),
    ), doc=f"Angle errors of the {what} encoder: a_read = a + s a + A1 sin(a + p1) "
           "+ A2 sin(2 a + p2) + noise.")


SECTION = Section("turntable", (
    Key("sequence", "yuan16", "indexing sequence: a built-in (" + ", ".join(_schedule.BUILTIN)
        + "; docs/gimbal.md) or a schedule YAML file (a path, or the name of an installed "
        "example such as schedule-4step.yaml)", kind="str"),
    Key("rate_deg_s", 12.0, "turn rate of the built-in sequence [deg/s]", lo=0.0, lo_open=True,
        hi=1000.0),
    Key("stop_s", 30.0, "stop time before each turn of the built-in sequence [s]", lo=0.0,
        lo_open=True, hi=1e6),
    Key("accel_deg_s2", 0.0, "angular acceleration limit of the built-in sequence's turns "
        "[deg/s^2]; 0 = constant-rate turns (the paper)", lo=0.0, hi=1e5),
    Key("publish_rate_hz", 0.0, "gimbal state publication rate [Hz]; 0 = the IMU rate (the INS "
        "pairs gimbal and IMU samples by stamp, so keep 0 unless you only visualise)",
        lo=0.0, hi=2000.0),
    Key("tf_rate_hz", 10.0, "rate of the gimbal's /tf transforms base_link -> rins_outer -> "
        "rins_imu (true joint angles) for RViz and Foxglove [Hz]; 0 = no /tf", lo=0.0,
        hi=2000.0),
    Section("encoder", (
        Key("resolution_arcsec", 0.0, "encoder quantization step [arcsec]; 0 = exact angles",
            lo=0.0, hi=3600.0),
        Key("latency_s", 0.0, "encoder reading latency [s]: reported angle is the true angle "
            "this long ago", lo=0.0, hi=1.0),
        Key("seed", 0, "seed of the encoders' white reading noise (a pure function of the "
            "stamp, the joint and this seed)", kind="int", lo=0, hi=2**31 - 1),
        _joint_section("outer", "outer joint (about base_link x)"),
        _joint_section("inner", "inner joint (about the outer frame's z)"),
    ), doc="Encoder model: reported angles vs true angles (reported = true by default)."),
    Section("servo", (
        Key("settling_arcsec", 0.0, "stop settling error, 1-sigma [arcsec]: each turn ends "
            "off its commanded angle by an offset drawn per step of the cycle (from "
            "turntable.servo.seed), the same every cycle; the truth and the encoders follow "
            "the offset joints", lo=0.0, hi=3600.0),
        Key("seed", 0, "seed of the per-step settling offsets", kind="int", lo=0,
            hi=2**31 - 1),
        Key("ripple_percent", 0.0, "rate ripple during turns, amplitude in percent of the "
            "turn's cruise rate: rate (1 + r sin(2 pi n u + phase)), u the fraction of the "
            "turn", lo=0.0, hi=50.0),
        Key("ripple_cycles_per_turn", 1, "whole ripple cycles per turn n (so each turn still "
            "ends on its angle)", kind="int", lo=1, hi=10000),
        Key("ripple_phase_deg", 0.0, "phase of the ripple at the start of each turn [deg]",
            lo=-360.0, hi=360.0),
    ), doc="Servo errors of the joints (rins_kinematics.servo, docs/gimbal.md): the joints "
           "follow a servo schedule, the command is the nominal one. Zero by default."),
    Section("geometry", (
        Key("nonorthogonality_arcsec", 0.0, "non-orthogonality of the two gimbal axes: tilt of "
            "the inner axis towards the outer axis (+x), in the outer frame [arcsec]",
            lo=-3600.0, hi=3600.0),
        Key("base_misalignment_arcsec", [0.0, 0.0, 0.0], "gimbal base to base_link "
            "misalignment, a small rotation vector [x, y, z] in base_link axes [arcsec]",
            kind="vec3", lo=-3600.0, hi=3600.0),
    ), doc="Real gimbal geometry (rins_kinematics.installation, docs/gimbal.md): the truth "
           "uses it, the INS the nominal Rx(outer) Rz(inner). Zero by default."),
), doc="The dual-axis gimbal and its indexing sequence.")

#: Keys that shape only the built-in sequence (a schedule file carries its own values).
_BUILTIN_ONLY = ("rate_deg_s", "stop_s", "accel_deg_s2")


@dataclass(frozen=True)
class EncoderConfig:
    """Validated ``turntable.encoder.*`` keys (see :class:`rins_turntable.encoder.EncoderModel`)."""

    resolution_arcsec: float = 0.0
    latency_s: float = 0.0
    seed: int = 0
    outer: JointErrors = field(default_factory=JointErrors)
    inner: JointErrors = field(default_factory=JointErrors)

    @classmethod
    def from_values(cls, v: Mapping[str, Any]) -> EncoderConfig:
        """From the parsed ``turntable.encoder`` mapping (joint sub-sections as mappings)."""
        v = dict(v)
        return cls(outer=JointErrors(**v.pop("outer")), inner=JointErrors(**v.pop("inner")), **v)


@dataclass(frozen=True)
class ServoConfig:
    """Validated ``turntable.servo.*`` keys (see :mod:`rins_kinematics.servo`)."""

    settling_arcsec: float = 0.0
    seed: int = 0
    ripple_percent: float = 0.0
    ripple_cycles_per_turn: int = 1
    ripple_phase_deg: float = 0.0

    def apply(self, schedule: _schedule.Schedule) -> _schedule.Schedule:
        """The schedule the joints follow when commanded ``schedule`` (itself when every
        term is zero or it has no turns)."""
        offsets = _servo.settling_offsets(len(schedule.steps), self.settling_arcsec * ARCSEC,
                                          self.seed)
        return _servo.servo_schedule(schedule, offsets, self.ripple_percent * PERCENT,
                                     self.ripple_cycles_per_turn, self.ripple_phase_deg * DEG)


@dataclass(frozen=True)
class GeometryConfig:
    """Validated ``turntable.geometry.*`` keys (see :mod:`rins_kinematics.installation`)."""

    nonorthogonality_arcsec: float = 0.0
    base_misalignment_arcsec: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class TurntableConfig:
    """Validated turntable configuration (see :data:`SECTION` for units).

    Build with :meth:`from_dict`, which checks every key and that the sequence compiles
    (a bad name or schedule file is a :class:`UserError` at load time, not later).
    """

    sequence: str = "yuan16"
    rate_deg_s: float = 12.0
    stop_s: float = 30.0
    accel_deg_s2: float = 0.0
    publish_rate_hz: float = 0.0
    tf_rate_hz: float = 10.0
    encoder: EncoderConfig = field(default_factory=EncoderConfig)
    servo: ServoConfig = field(default_factory=ServoConfig)
    geometry: GeometryConfig = field(default_factory=GeometryConfig)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | None, prefix: str = "turntable"
                  ) -> TurntableConfig:
        """Validated config from the ``turntable`` mapping of a scenario (or node parameters).

        Raises
        ------
        UserError
            Naming the key (``turntable.rate_deg_s``...), the value and what is allowed;
            for a schedule file, the file and the step field.
        """
        v = parse(SECTION, data, prefix)
        enc = EncoderConfig.from_values(v.pop("encoder"))
        cfg = cls(encoder=enc, servo=ServoConfig(**v.pop("servo")),
                  geometry=GeometryConfig(**v.pop("geometry")), **v)
        if cfg.is_file():
            for k in _BUILTIN_ONLY:
                if getattr(cfg, k) != getattr(cls, k):
                    raise UserError(
                        f"{prefix}.{k}: {getattr(cfg, k)!r} is not allowed with "
                        f"{prefix}.sequence={cfg.sequence!r}; it shapes the built-in sequences "
                        f"only (allowed: the default {getattr(cls, k)!r}); set the steps' "
                        "values in the schedule file")
        cfg.joint_schedule()  # a bad sequence or servo term is an error now, not later
        cfg.block_schedule()  # so is geometry the sequence cannot have (two-axis turns)
        return cfg

    def is_file(self) -> bool:
        """Whether ``sequence`` names a schedule YAML file (not a built-in)."""
        return self.sequence.endswith((".yaml", ".yml"))

    def schedule(self) -> _schedule.Schedule:
        """The schedule these keys select (built-in by name, or a YAML file)."""
        if self.is_file():
            return _schedule.load(self.sequence,
                                  where=f"turntable.sequence file {self.sequence!r}")
        accel = self.accel_deg_s2 or None
        return _schedule.builtin(self.sequence, self.rate_deg_s, self.stop_s, accel)

    def joint_schedule(self) -> _schedule.Schedule:
        """The schedule the joints really follow: :meth:`schedule` with the servo errors
        of ``turntable.servo.*`` (the same object's equal when they are zero). The truth
        and the encoders use it; the command is :meth:`schedule`."""
        return self.servo.apply(self.schedule())

    def installation(self, mounting_misalignment_arcsec=(0.0, 0.0, 0.0)
                     ) -> _installation.Installation:
        """The real gimbal geometry: ``turntable.geometry.*`` with the IMU block's mounting
        (``imu.mounting_misalignment_arcsec``, of the IMU section)."""
        g = self.geometry
        return _installation.Installation.from_arcsec(
            g.nonorthogonality_arcsec, g.base_misalignment_arcsec, mounting_misalignment_arcsec)

    def block_schedule(self, mounting_misalignment_arcsec=(0.0, 0.0, 0.0),
                       joints: _schedule.Schedule | None = None) -> _schedule.Schedule:
        """The schedule the IMU block really follows: the joints' (``joints``, default
        :meth:`joint_schedule`) in the real geometry
        (:func:`rins_kinematics.installation.true_schedule`; ``joints`` itself when every
        angle is zero). What every truth is built from; the encoders read the joints', the
        INS assumes the nominal geometry."""
        return _installation.true_schedule(joints or self.joint_schedule(),
                                           self.installation(mounting_misalignment_arcsec))

    def encoder_model(self) -> EncoderModel:
        """The encoder model of ``turntable.encoder.*`` (exact by default)."""
        e = self.encoder
        return EncoderModel(e.resolution_arcsec, e.latency_s, e.outer, e.inner, e.seed)

    def publish_rate(self, imu_rate_hz: float) -> float:
        """Gimbal publication rate [Hz]: ``publish_rate_hz``, or the IMU rate when it is 0."""
        rate = self.publish_rate_hz or imu_rate_hz
        if not (isinstance(rate, (int, float)) and math.isfinite(rate) and rate > 0):
            raise UserError(f"rate_hz: {imu_rate_hz!r} is not allowed; expected the IMU rate, "
                            "a finite number > 0 [Hz]")
        return float(rate)
