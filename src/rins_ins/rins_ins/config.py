"""Scenario keys of the INS (``ins.*``) and their validated dataclass (ROS-free).

The same :data:`SECTION` validates scenario YAML and ``--set`` values, declares the
INS node's parameters (``rins_common.ros_params.declare_section``) and generates the
README key table. :class:`InsConfig` is what the strapdown core, the stream
synchroniser and the node consume.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from rins_common.config import Key, Section, parse
from rins_common.conventions import VERTICAL_FREE, VERTICAL_HOLD
from rins_common.topics import FLOW_WINDOW_S

#: Navigate the IMU block and un-rotate the solution for the outputs (default).
NAV_FRAME_BLOCK = "block"
#: Un-rotate the increments with the gimbal angles first, then navigate the vehicle.
NAV_FRAME_VEHICLE = "vehicle"
#: Geodetic latitude/longitude/ENU mechanization (the default; singular at the poles).
MECHANIZATION_GEODETIC = "geodetic"
#: Wander-azimuth mechanization (rins_ins.wander): valid everywhere.
MECHANIZATION_WANDER = "wander"
# The ins.vertical modes VERTICAL_HOLD (default) and VERTICAL_FREE are
# rins_common.conventions' (the analytic error model takes the same modes).

SECTION = Section("ins", (
    Key("output_rate_hz", 1.0, "rate of /rins/ins/{fix,odom,imu,error} in simulated time [Hz]",
        lo=0.0, lo_open=True, hi=2000.0),
    Key("tf_rate_hz", 10.0, "most frequent /tf map -> rins_ins/base_link (the INS's estimate), "
        "at output stamps [Hz]; 0 = no /tf (a viewer needs no more, and each message costs the "
        "INS time on the latency path)", lo=0.0, hi=2000.0),
    Key("nav_frame", NAV_FRAME_BLOCK, "frame the strapdown equations integrate: block (the "
        "rotating IMU block, un-rotated for outputs only) or vehicle (increments un-rotated by "
        "the gimbal angles first)", kind="choice", choices=(NAV_FRAME_BLOCK, NAV_FRAME_VEHICLE)),
    Key("mechanization", MECHANIZATION_GEODETIC, "strapdown equations: geodetic (latitude, "
        "longitude, ENU: divides by cos(lat), not for the poles) or wander (wander azimuth: "
        "valid everywhere, the poles included; docs/navigation.md)", kind="choice",
        choices=(MECHANIZATION_GEODETIC, MECHANIZATION_WANDER)),
    Key("vertical", VERTICAL_HOLD, "vertical channel: hold (height held to site.height_m, "
        "vertical velocity zero: a moored ship) or free (free-inertial, diverges)",
        kind="choice", choices=(VERTICAL_HOLD, VERTICAL_FREE)),
    Key("initial_attitude_error_arcsec", (0.0, 0.0, 0.0), "initial attitude error of the block "
        "as small ENU rotation angles (E, N, U) applied to the true attitude [arcsec]",
        kind="vec3", lo=-360000.0, hi=360000.0),
    Key("initial_velocity_error_m_s", (0.0, 0.0, 0.0), "initial velocity error (E, N, U) "
        "[m/s]", kind="vec3", lo=-1000.0, hi=1000.0),
    Key("initial_position_error_m", (0.0, 0.0, 0.0), "initial position error (E, N, U) [m]; "
        "U has no effect with vertical: hold", kind="vec3", lo=-1e5, hi=1e5),
    Key("sync_timeout_s", 1.5, "longest wait, in simulated time, for the gimbal sample with an "
        "IMU sample's stamp (or for truth) before going on without it and flagging it; below "
        f"the {FLOW_WINDOW_S:g} s flow window so a dead partner cannot stall the graph [s]",
        lo=0.0, lo_open=True, hi=FLOW_WINDOW_S, hi_open=True),
    Key("sync_buffer_samples", 20000, "bound on the samples held by the synchroniser per "
        "stream; the oldest is released (IMU) or dropped (gimbal) beyond it [count]",
        kind="int", lo=16, hi=10_000_000),
    Key("gap_threshold_periods", 1.5, "an IMU stamp step longer than this many nominal IMU "
        "periods (the shortest step seen) is a gap: flagged, counted and bridged [count]",
        lo=1.0, lo_open=True, hi=1000.0),
    Key("clock_jump_s", 2.5, "an IMU stamp older than the newest consumed one by more than "
        "this is a clock jump back (the INS restarts from its initial state at the new time); "
        "less is a stray backwards sample (dropped); keep it above the flow window, which "
        "one stream may lead the other by [s]", lo=0.0, lo_open=True, hi=1e6),
), doc="Strapdown navigation: frames, vertical channel, initial errors, stream handling.")


@dataclass(frozen=True)
class InsConfig:
    """Validated INS configuration (see :data:`SECTION` for units and ranges)."""

    output_rate_hz: float = 1.0
    tf_rate_hz: float = 10.0
    nav_frame: str = NAV_FRAME_BLOCK
    mechanization: str = MECHANIZATION_GEODETIC
    vertical: str = VERTICAL_HOLD
    initial_attitude_error_arcsec: tuple[float, float, float] = (0.0, 0.0, 0.0)
    initial_velocity_error_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    initial_position_error_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    sync_timeout_s: float = 1.5
    sync_buffer_samples: int = 20000
    gap_threshold_periods: float = 1.5
    clock_jump_s: float = 2.5

    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | None, prefix: str = "ins") -> InsConfig:
        """Validate ``data`` (the scenario's ``ins`` mapping or the node's parameters).

        Raises
        ------
        rins_common.errors.UserError
            Naming the key (``prefix.key``), the value and what is allowed.
        """
        return cls(**parse(SECTION, data, prefix))

    @property
    def hold_height(self) -> bool:
        """True when the vertical channel is held to the site reference."""
        return self.vertical == VERTICAL_HOLD


__all__ = ["SECTION", "InsConfig", "NAV_FRAME_BLOCK", "NAV_FRAME_VEHICLE",
           "MECHANIZATION_GEODETIC", "MECHANIZATION_WANDER", "VERTICAL_HOLD",
           "VERTICAL_FREE"]
