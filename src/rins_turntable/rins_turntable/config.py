"""Scenario keys of the turntable (ROS-free) and the schedule they select."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from rins_common.config import Key, Section, parse

from . import schedule as _schedule

SECTION = Section("turntable", (
    Key("sequence", "yuan16", "indexing sequence: yuan16, none, or a schedule YAML file",
        kind="str"),
    Key("rate_deg_s", 12.0, "turn rate of the built-in sequence [deg/s]", lo=0.0, lo_open=True,
        hi=1000.0),
    Key("stop_s", 30.0, "stop time before each turn of the built-in sequence [s]", lo=0.0,
        lo_open=True, hi=1e6),
    Key("accel_deg_s2", 0.0, "angular acceleration limit of turns [deg/s^2]; 0 = constant-rate "
        "turns (the paper)", lo=0.0, hi=1e5),
    Key("publish_rate_hz", 0.0, "gimbal state publication rate [Hz]; 0 = the IMU rate",
        lo=0.0, hi=2000.0),
    Section("encoder", (
        Key("resolution_arcsec", 0.0, "encoder quantization step [arcsec]; 0 = exact angles",
            lo=0.0, hi=3600.0),
        Key("latency_s", 0.0, "encoder reading latency [s]: reported angle is the true angle "
            "this long ago", lo=0.0, hi=1.0),
    ), doc="Encoder model: reported angles vs true angles (reported = true by default)."),
), doc="The dual-axis gimbal and its indexing sequence.")


@dataclass(frozen=True)
class EncoderConfig:
    resolution_arcsec: float = 0.0
    latency_s: float = 0.0


@dataclass(frozen=True)
class TurntableConfig:
    """Validated turntable configuration (see :data:`SECTION` for units)."""

    sequence: str = "yuan16"
    rate_deg_s: float = 12.0
    stop_s: float = 30.0
    accel_deg_s2: float = 0.0
    publish_rate_hz: float = 0.0
    encoder: EncoderConfig = EncoderConfig()

    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | None, prefix: str = "turntable"
                  ) -> "TurntableConfig":
        v = parse(SECTION, data, prefix)
        enc = EncoderConfig(**v.pop("encoder"))
        cfg = cls(encoder=enc, **v)
        cfg.schedule()  # a bad sequence name or schedule file is an error now, not later
        return cfg

    def schedule(self) -> _schedule.Schedule:
        """The schedule these keys select (built-in by name, or a YAML file)."""
        accel = self.accel_deg_s2 or None
        if self.sequence.endswith((".yaml", ".yml")):
            return _schedule.load(self.sequence)
        return _schedule.builtin(self.sequence, self.rate_deg_s, self.stop_s, accel)
