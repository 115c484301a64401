"""The batch engine's outputs bag: what the graph's INS publishes, at the output rate.

The message contents come from the same field functions the INS node uses
(:mod:`rins_ins.outputs`), so ``./rins report`` reads a batch bag exactly like a
recorded one. IMU-rate topics are not written (a 14-day run would need 10^8
messages); the gimbal state is written at the output rate for the report's timeline.
"""
from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from rins_common import topics as T
from rins_ins import outputs as O
from rins_kinematics.schedule import GimbalSample
from rins_kinematics.truth import truth_state, vehicle_truth_state
from rins_kinematics.vehicle import Vehicle

from .alignment_seed import scenario_tracker
from .bag import BagWriter, typestore
from .batch import Chunk
from .scenario import Scenario

_ERROR_KEYS = ("lat_error_m", "lon_error_m", "height_error_m", "lat_error_arcsec",
               "lon_error_arcsec", "velocity_error_enu", "roll_error_rad", "pitch_error_rad",
               "heading_error_rad", "radial_error_m", "radial_error_nmi")


def build_message(msgtype: str, fields: Mapping[str, Any] | None) -> Any:
    """A rosbags message object of ``msgtype`` from nested field dicts (missing = zero)."""
    from rosbags.interfaces import Nodetype

    store = typestore()
    fields = fields or {}
    kwargs: dict[str, Any] = {}
    for name, (nodetype, detail) in store.fielddefs[msgtype][1]:
        value = fields.get(name)
        if nodetype == Nodetype.NAME:
            kwargs[name] = build_message(detail, value)
        elif nodetype == Nodetype.BASE:
            kind = detail[0]
            if kind == "string":
                kwargs[name] = "" if value is None else str(value)
            elif kind == "bool":
                kwargs[name] = bool(value)
            elif kind.startswith("float"):
                kwargs[name] = 0.0 if value is None else float(value)
            else:
                kwargs[name] = 0 if value is None else int(value)
        else:   # ARRAY or SEQUENCE
            (subtype, subdetail), length = detail
            if subtype == Nodetype.NAME:
                kwargs[name] = [build_message(subdetail, v) for v in (value or [])]
            elif subdetail[0] == "string":
                kwargs[name] = [str(v) for v in (value or [])]
            else:
                n = length if nodetype == Nodetype.ARRAY else len(value or [])
                arr = np.zeros(n, dtype=np.dtype(subdetail[0]) if subdetail[0] != "octet"
                               else np.uint8)
                if value is not None:
                    arr[:] = value
                kwargs[name] = arr
    return store.types[msgtype](**kwargs)


def gimbal_state_fields(s: GimbalSample, i: int) -> dict[str, Any]:
    """``rins_msgs/GimbalState`` fields of sample ``i`` (the turntable node's mapping)."""
    q = s.rot_vehicle_imu[i]
    w = s.omega_vi_i[i]
    return {"header": O.header_fields(int(s.t_ns[i]), T.FRAME_VEHICLE),
            "cycle": int(s.cycle[i]), "step": int(s.step[i]), "phase": int(s.phase[i]),
            "time_in_step_s": float(s.time_in_step_s[i]),
            "outer_angle_rad": float(s.angles_rad[i, 0]),
            "inner_angle_rad": float(s.angles_rad[i, 1]),
            "outer_rate_rad_s": float(s.rates_rad_s[i, 0]),
            "inner_rate_rad_s": float(s.rates_rad_s[i, 1]),
            "orientation": {"x": q[0], "y": q[1], "z": q[2], "w": q[3]},
            "omega_vb_imu": {"x": w[0], "y": w[1], "z": w[2]}}


class OutputBag:
    """Writes a batch run's outputs as an MCAP rosbag2 bag (``./rins batch --out DIR``).

    Topics: /rins/scenario, /rins/imu/error_model (latched), and at the output rate
    /rins/ins/error, /rins/ins/fix, /rins/ins/odom, /rins/ins/imu, /rins/truth/fix,
    /rins/gimbal/state; once, /rins/ins/alignment of a self-aligning INS.
    """

    def __init__(self, path: str | Path, scenario: Scenario, error_model: Mapping[str, Any],
                 compression: str = "zstd"):
        self.scenario = scenario
        self.writer = BagWriter(path, compression)
        self.site = scenario.site
        # the truth the imu_sim node publishes: the static site or the moving vehicle
        self.vehicle = Vehicle(scenario.vehicle, scenario.site) if scenario.vehicle.moving \
            else None
        # the INS node's covariance source, built the same way from the same scenario
        # (seeded with a self-alignment's covariance as the emulated INS seeds it)
        tracker = scenario_tracker(scenario)
        self.covariance = tracker if tracker.enabled else None
        self.writer.write_msg(T.SCENARIO, 0, build_message(
            "std_msgs/msg/String", {"data": scenario.to_yaml()}))
        self.writer.write_msg(T.IMU_ERROR_MODEL, 0, build_message(
            "rins_msgs/msg/ImuErrorModel", {"header": O.header_fields(0, T.FRAME_IMU),
                                            **error_model}))

    def write_chunk(self, chunk: Chunk) -> None:
        """Write the outputs of one chunk."""
        sol, err, gimbal = chunk.solution, chunk.errors, chunk.gimbal
        w = self.writer
        site = self.site
        truth = truth_state(site, sol.t_ns) if self.vehicle is None else \
            vehicle_truth_state(self.vehicle, sol.t_ns)
        n = len(sol.t_ns)
        t_lat, t_lon, t_h = (np.broadcast_to(np.asarray(v, dtype=float), (n,))
                             for v in (truth.lat_rad, truth.lon_rad, truth.height_m))
        enu = O.local_enu_m(sol.lat_rad, sol.lon_rad, sol.height_m, site.lat_rad, site.lon_rad,
                            site.height_m)
        w_nv = O.omega_nv_v(sol.lat_rad, sol.height_m, sol.vel_n, sol.rot_n_vehicle,
                            sol.omega_iv_v)
        counters = O.Counters()
        for i, t in enumerate(sol.t_ns.tolist()):
            counters.imu_samples = int(err.imu_samples[i])
            row = {k: err.fields[k][i] for k in _ERROR_KEYS}
            w.write_msg(T.INS_ERROR, t, build_message(
                "rins_msgs/msg/NavError", O.nav_error_fields(t, row, 0, counters)))
            cov = self.covariance(t) if self.covariance is not None else None
            w.write_msg(T.INS_FIX, t, build_message("sensor_msgs/msg/NavSatFix", O.fix_fields(
                t, sol.lat_rad[i], sol.lon_rad[i], sol.height_m[i], *(cov or ()))))
            w.write_msg(T.INS_ODOM, t, build_message("nav_msgs/msg/Odometry", O.odom_fields(
                t, enu[i], sol.vel_n[i], sol.rot_n_vehicle[i], w_nv[i])))
            w.write_msg(T.INS_IMU, t, build_message("sensor_msgs/msg/Imu", O.imu_fields(
                t, sol.rot_n_vehicle[i], sol.omega_iv_v[i], sol.f_v[i])))
            w.write_msg(T.TRUTH_FIX, t, build_message("sensor_msgs/msg/NavSatFix", O.fix_fields(
                t, t_lat[i], t_lon[i], t_h[i])))
            w.write_msg(T.GIMBAL_STATE, t, build_message("rins_msgs/msg/GimbalState",
                                                         gimbal_state_fields(gimbal, i)))

    def write_alignment(self, report: Any) -> None:
        """``/rins/ins/alignment`` of a :class:`rins_ins.alignment.AlignmentReport` (what the
        INS node publishes when its alignment ends), at the alignment's end."""
        self.writer.write_msg(T.INS_ALIGNMENT, report.t_ns, build_message(
            "rins_msgs/msg/Alignment", O.alignment_fields(report)))

    def close(self) -> None:
        self.writer.close()


__all__ = ["OutputBag", "build_message", "gimbal_state_fields"]
