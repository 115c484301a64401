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
from rins_common.errors import UserError
from rins_common.topics import FLOW_WINDOW_S

#: Navigate the IMU block and un-rotate the solution for the outputs (default).
NAV_FRAME_BLOCK = "block"
#: Un-rotate the increments with the gimbal angles first, then navigate the vehicle.
NAV_FRAME_VEHICLE = "vehicle"
#: Geodetic latitude/longitude/ENU mechanization (the default; singular at the poles).
MECHANIZATION_GEODETIC = "geodetic"
#: Wander-azimuth mechanization (rins_ins.wander): valid everywhere.
MECHANIZATION_WANDER = "wander"
#: Start from the truth plus the configured initial errors (ins.alignment, default).
ALIGNMENT_TRUTH = "truth"
#: Align at rest from gravity and the Earth's rate (rins_ins.alignment).
ALIGNMENT_GYROCOMPASS = "gyrocompass"
# The ins.vertical modes VERTICAL_HOLD (default) and VERTICAL_FREE are
# rins_common.conventions' (the analytic error model takes the same modes).
#: ``vertical: hold`` to the site's height, vertical velocity zero (the default).
HEIGHT_REFERENCE_SITE = "site"
#: ``vertical: hold`` to an external height measurement stream (rins_ins.wander, H1-H3).
HEIGHT_REFERENCE_EXTERNAL = "external"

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
    Key("vertical", VERTICAL_HOLD, "vertical channel: hold (height held to a height "
        "reference, ins.height_reference) or free (free-inertial, diverges)",
        kind="choice", choices=(VERTICAL_HOLD, VERTICAL_FREE)),
    Key("height_reference", HEIGHT_REFERENCE_SITE, "what vertical: hold holds the height "
        "to: site (h = site.height_m, vertical velocity zero: a ship at rest on a calm sea) or "
        "external (a measured height stream, truth plus ins.height_reference_noise_m as a "
        "depth sensor gives, through a third-order damping loop of time constant "
        "ins.height_reference_tau_s: the heaving ship's vertical velocity; needs "
        "mechanization: wander; docs/navigation.md)", kind="choice",
        choices=(HEIGHT_REFERENCE_SITE, HEIGHT_REFERENCE_EXTERNAL)),
    Key("height_reference_noise_m", 0.05, "1-sigma white noise of each sample of the external "
        "height reference (one per IMU sample, seeded by imu.seed) [m]", lo=0.0, hi=100.0),
    Key("height_reference_tau_s", 100.0, "time constant of the external height reference "
        "loop (triple pole at -1/tau: gains 3/tau, 3/tau^2, 1/tau^3) [s]", lo=1.0, hi=1e5),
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
    Key("alignment", ALIGNMENT_TRUTH, "initial attitude: truth (the true state plus the initial_* "
        "errors) or gyrocompass (self-alignment at rest from gravity and the Earth's rate over "
        "the first alignment_s, the gimbal running its sequence; navigation starts at its "
        "end; initial_attitude/velocity errors then unused: docs/navigation.md, Self-alignment)",
        kind="choice", choices=(ALIGNMENT_TRUTH, ALIGNMENT_GYROCOMPASS)),
    Key("alignment_s", 600.0, "duration of the gyrocompass alignment at the start of the run "
        "(its first 10 % coarse, the rest the fine Kalman filter); the run's duration_s "
        "includes it [s]", lo=10.0, hi=1e6),
    Key("alignment_gyro_bias_sigma_deg_h", 0.003, "fine-alignment filter: prior 1-sigma of "
        "each gyro bias, block axes (the unit's residual bias spec) [deg/h]", lo=0.0, hi=100.0),
    Key("alignment_accel_bias_sigma_ug", 30.0, "fine-alignment filter: prior 1-sigma of each "
        "accelerometer bias, block axes [ug]", lo=0.0, hi=1e5),
    Key("alignment_gyro_scale_factor_sigma_ppm", 4.0, "fine-alignment filter: prior 1-sigma "
        "of each gyro scale factor (the gimbal's turns multiply it) [ppm]", lo=0.0, hi=1e5),
    Key("alignment_gyro_misalignment_sigma_arcsec", 4.0, "fine-alignment filter: prior "
        "1-sigma of each gyro misalignment Gsf_ij [arcsec]", lo=0.0, hi=3600.0),
    Key("alignment_accel_scale_factor_sigma_ppm", 40.0, "fine-alignment filter: prior "
        "1-sigma of each accelerometer scale factor [ppm]", lo=0.0, hi=1e5),
    Key("alignment_accel_misalignment_sigma_arcsec", 5.0, "fine-alignment filter: prior "
        "1-sigma of each accelerometer misalignment Asf_ij [arcsec]", lo=0.0, hi=3600.0),
    Key("alignment_gyro_bias_drift_deg_h", 0.0005, "fine-alignment filter: 1-sigma change "
        "of each gyro bias over the alignment (warm-up, instability; a random walk) [deg/h]",
        lo=0.0, hi=100.0),
    Key("alignment_accel_bias_drift_ug", 5.0, "fine-alignment filter: 1-sigma change of "
        "each accelerometer bias over the alignment (warm-up; a random walk) [ug]",
        lo=0.0, hi=1e5),
    Key("alignment_arw_deg_rth", 0.0007, "fine-alignment filter: gyro angle random walk "
        "[deg/sqrt(h)]", lo=0.0, hi=10.0),
    Key("alignment_vrw_ug_rthz", 5.0, "fine-alignment filter: accelerometer velocity random "
        "walk [ug/sqrt(Hz)]", lo=0.0, hi=1e5),
    Key("alignment_velocity_sigma_m_s", 0.003, "fine-alignment filter: 1-sigma of the "
        "zero-velocity measurement at 1 Hz (mooring and sea-state motion) [m/s]",
        lo=0.0, lo_open=True, hi=100.0),
    Key("lever_arm_compensation", False, "remove from each accelerometer's increment the "
        "lever-arm terms of its known position (ins.accel_position_*_m) with the INS's own "
        "gyro rates, before the strapdown (rins_ins.lever_arm; docs/imu.md, Size effect)",
        kind="bool"),
    *(Key(f"accel_position_{a}_m", (0.0, 0.0, 0.0), f"the INS's record of the {a} "
          "accelerometer's position relative to the gimbal's rotation centre (the navigation "
          "point), IMU block axes [x, y, z]; exact calibration: imu.lever_arm_m + "
          f"imu.accel.position_{a}_m; used with lever_arm_compensation [m]", kind="vec3",
          lo=-10.0, hi=10.0) for a in "xyz"),
), doc="Strapdown navigation: frames, vertical channel, initial errors, alignment, stream "
   "handling.")


@dataclass(frozen=True)
class InsConfig:
    """Validated INS configuration (see :data:`SECTION` for units and ranges)."""

    output_rate_hz: float = 1.0
    tf_rate_hz: float = 10.0
    nav_frame: str = NAV_FRAME_BLOCK
    mechanization: str = MECHANIZATION_GEODETIC
    vertical: str = VERTICAL_HOLD
    height_reference: str = HEIGHT_REFERENCE_SITE
    height_reference_noise_m: float = 0.05
    height_reference_tau_s: float = 100.0
    initial_attitude_error_arcsec: tuple[float, float, float] = (0.0, 0.0, 0.0)
    initial_velocity_error_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    initial_position_error_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    sync_timeout_s: float = 1.5
    sync_buffer_samples: int = 20000
    gap_threshold_periods: float = 1.5
    clock_jump_s: float = 2.5
    alignment: str = ALIGNMENT_TRUTH
    alignment_s: float = 600.0
    alignment_gyro_bias_sigma_deg_h: float = 0.003
    alignment_accel_bias_sigma_ug: float = 30.0
    alignment_gyro_scale_factor_sigma_ppm: float = 4.0
    alignment_gyro_misalignment_sigma_arcsec: float = 4.0
    alignment_accel_scale_factor_sigma_ppm: float = 40.0
    alignment_accel_misalignment_sigma_arcsec: float = 5.0
    alignment_gyro_bias_drift_deg_h: float = 0.0005
    alignment_accel_bias_drift_ug: float = 5.0
    alignment_arw_deg_rth: float = 0.0007
    alignment_vrw_ug_rthz: float = 5.0
    alignment_velocity_sigma_m_s: float = 0.003
    lever_arm_compensation: bool = False
    accel_position_x_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    accel_position_y_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    accel_position_z_m: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | None, prefix: str = "ins") -> InsConfig:
        """Validate ``data`` (the scenario's ``ins`` mapping or the node's parameters).

        Raises
        ------
        rins_common.errors.UserError
            Naming the key (``prefix.key``), the value and what is allowed.
        """
        cfg = cls(**parse(SECTION, data, prefix))
        if cfg.external_height and cfg.mechanization != MECHANIZATION_WANDER:
            raise UserError(f"{prefix}.height_reference: {cfg.height_reference!r} is not "
                            f"allowed with {prefix}.mechanization: {cfg.mechanization!r}; "
                            f"allowed: {HEIGHT_REFERENCE_SITE!r}, or mechanization "
                            f"{MECHANIZATION_WANDER!r}")
        if cfg.lever_arm_compensation and not any(any(p) for p in cfg.accel_positions_m):
            raise UserError(f"{prefix}.lever_arm_compensation: true is not allowed with "
                            f"{prefix}.accel_position_x_m, _y_m, _z_m all [0, 0, 0] (nothing "
                            "to compensate); allowed: false, or the accelerometers' positions "
                            "(imu.lever_arm_m + imu.accel.position_*_m)")
        return cfg

    @property
    def accel_positions_m(self) -> tuple[tuple[float, float, float], ...]:
        """Rows ``accel_position_{x,y,z}_m`` (3, 3) [m, block axes]: where the INS knows
        its accelerometers to be (:mod:`rins_ins.lever_arm`)."""
        return (tuple(self.accel_position_x_m), tuple(self.accel_position_y_m),
                tuple(self.accel_position_z_m))

    @property
    def gyrocompass(self) -> bool:
        """True when the INS aligns itself (``alignment: gyrocompass``)."""
        return self.alignment == ALIGNMENT_GYROCOMPASS

    @property
    def hold_height(self) -> bool:
        """True when the vertical channel is held to the site's height (``vertical: hold``
        with ``height_reference: site``)."""
        return self.vertical == VERTICAL_HOLD and self.height_reference == HEIGHT_REFERENCE_SITE

    @property
    def external_height(self) -> bool:
        """True when the vertical channel follows the external height reference stream."""
        return self.vertical == VERTICAL_HOLD and \
            self.height_reference == HEIGHT_REFERENCE_EXTERNAL

    def height_loop_gains(self) -> tuple[float, float, float]:
        """Gains ``(k1 [1/s], k2 [1/s^2], k3 [1/s^3])`` of the external height loop (H2):
        a triple pole at ``-1 / height_reference_tau_s``."""
        tau = self.height_reference_tau_s
        return 3.0 / tau, 3.0 / tau ** 2, 1.0 / tau ** 3


__all__ = ["SECTION", "InsConfig", "NAV_FRAME_BLOCK", "NAV_FRAME_VEHICLE",
           "MECHANIZATION_GEODETIC", "MECHANIZATION_WANDER", "VERTICAL_HOLD",
           "VERTICAL_FREE", "ALIGNMENT_TRUTH", "ALIGNMENT_GYROCOMPASS",
           "HEIGHT_REFERENCE_SITE", "HEIGHT_REFERENCE_EXTERNAL"]
