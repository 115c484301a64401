"""ROS parameters files of the nodes of a run, from a resolved scenario (ROS-free).

Each node declares the scenario keys it needs as parameters (``rins_common.ros_params``);
the names are the dotted keys, so a parameters file nests them like the scenario YAML:

========== =============================================================================
node       parameters
========== =============================================================================
turntable  ``turntable.*`` (prefixed), ``rate_hz`` = ``imu.rate_hz`` (gimbal at the IMU
           stamps)
imu_sim    the ``imu.*`` keys without their prefix (``rate_hz``, ``gyro.bias_deg_h``, ...),
           ``site.*``, ``turntable.*`` (the same motion), ``vehicle.*`` (the vehicle it
           rides), ``output_rate_hz`` = ``ins.output_rate_hz`` (truth at the INS output
           stamps), ``height_reference``, ``height_reference_noise_m`` = the ``ins.*``
           keys (the external height sensor it simulates)
ins        the ``ins.*`` keys without their prefix, ``site.*``; on a moving vehicle also
           ``initial.*`` (:func:`initial_parameters`: the vehicle's true state at t = 0,
           what the batch engine starts its navigator from; also with gimbal geometry
           errors, then with the block's real attitude); ``initial_gimbal.*``
           (:func:`initial_gimbal_parameters`) when servo settling errors start the
           joints off zero
========== =============================================================================

Every node also gets ``use_sim_time: true``. The files use the ``/**`` wildcard, so they
apply whatever the node's name.
"""
from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from rins_common.rotation import quat_mul, quat_to_rotvec
from rins_common.site import Site
from rins_kinematics.installation import Installation, rot_vehicle_imu_zero
from rins_kinematics.servo import start_rotation
from rins_kinematics.vehicle import Vehicle, VehicleConfig
from rins_turntable.config import TurntableConfig

#: Node roles of a run, in start order.
ROLES: tuple[str, ...] = ("turntable", "imu", "ins")


def _plain(value: Any) -> Any:
    """Parameter values ROS accepts: tuples to lists, numbers as they are, None dropped."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items() if v is not None}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def initial_parameters(values: Mapping[str, Any]) -> dict[str, Any]:
    """The INS node's ``initial.*`` parameters: the vehicle's true state at t = 0
    (:meth:`rins_kinematics.vehicle.Vehicle.state`); empty for the static vehicle (the
    node then starts at the site at rest, as before). The attitude travels as a rotation
    vector (the round trip costs about 1e-16 rad).

    With gimbal geometry errors (``turntable.geometry.*``, ``imu.mounting_misalignment_arcsec``)
    the attitude is that of the vehicle times the block's real attitude at gimbal zero
    (:func:`rins_kinematics.installation.rot_vehicle_imu_zero`): the INS starts from the
    block's true attitude, as the batch engine's does (``BatchEngine._true_start``), also
    on the static vehicle."""
    vehicle = VehicleConfig.from_dict(values.get("vehicle"))
    geometry = (values.get("turntable") or {}).get("geometry") or {}
    inst = Installation.from_arcsec(
        geometry.get("nonorthogonality_arcsec", 0.0),
        geometry.get("base_misalignment_arcsec", (0.0, 0.0, 0.0)),
        (values.get("imu") or {}).get("mounting_misalignment_arcsec", (0.0, 0.0, 0.0)))
    if not vehicle.moving and inst.nominal:
        return {}
    site = Site(**values["site"])
    if vehicle.moving:
        s = Vehicle(vehicle, site).state(np.zeros(1, dtype=np.int64))
        lat, lon, h = float(s.lat_rad[0]), float(s.lon_rad[0]), float(s.height_m[0])
        vel, rot = s.vel_n[0].tolist(), s.rot_n_vehicle[0]
    else:
        lat, lon, h, vel, rot = site.lat_rad, site.lon_rad, site.height_m, [0.0] * 3, \
            np.asarray(site.rot_n_vehicle, dtype=float)
    if not inst.nominal:
        rot = quat_mul(rot, rot_vehicle_imu_zero(inst))
    return {"latitude_rad": float(lat), "longitude_rad": float(lon), "height_m": float(h),
            "velocity_enu_m_s": vel, "attitude_rotvec_rad": quat_to_rotvec(rot).tolist()}


def initial_gimbal_parameters(values: Mapping[str, Any]) -> dict[str, Any]:
    """The INS node's ``initial_gimbal.*`` parameters: where the joints start the run when
    the servo's settling errors leave them off zero (:func:`rins_kinematics.servo.start_rotation`,
    the batch engine's ``BatchEngine.gimbal0``); empty otherwise (gimbal zero)."""
    tt = values.get("turntable") or {}
    if not (tt.get("servo") or {}).get("settling_arcsec"):
        return {}
    q0 = start_rotation(TurntableConfig.from_dict(tt).joint_schedule())
    return {} if q0 is None else {"rotvec_rad": quat_to_rotvec(q0).tolist()}


def _height_reference(ins: Mapping[str, Any]) -> dict[str, Any]:
    """The IMU node's ``height_reference*`` parameters (the external height sensor it
    simulates), from the ``ins`` keys of the same names (none when absent)."""
    return {k: ins[k] for k in ("height_reference", "height_reference_noise_m") if k in ins}


def node_parameters(values: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """Nested parameters of each node role from the scenario's validated ``values``
    (``Scenario.values``: sections ``site``, ``vehicle``, ``turntable``, ``imu``, ``ins``)."""
    site = _plain(values["site"])
    turntable = _plain(values["turntable"])
    imu = _plain(values["imu"])
    ins = _plain(values["ins"])
    vehicle = _plain(values.get("vehicle") or {})
    initial = initial_parameters(values)
    gimbal0 = initial_gimbal_parameters(values)
    return {
        "turntable": {"turntable": turntable, "rate_hz": float(imu["rate_hz"]),
                      "use_sim_time": True},
        "imu": {**imu, "site": site, "turntable": turntable, "vehicle": vehicle,
                "output_rate_hz": float(ins["output_rate_hz"]), **_height_reference(ins),
                "use_sim_time": True},
        "ins": {**ins, "site": site, **({"initial": initial} if initial else {}),
                **({"initial_gimbal": gimbal0} if gimbal0 else {}), "use_sim_time": True},
    }


def params_yaml(params: Mapping[str, Any]) -> str:
    """A ROS 2 parameters file (``/**: ros__parameters: ...``) with ``params``."""
    return yaml.safe_dump({"/**": {"ros__parameters": _plain(params)}}, sort_keys=False)


def write_params_files(values: Mapping[str, Any], directory: str | Path,
                       roles: tuple[str, ...] = ROLES) -> dict[str, Path]:
    """Write ``<directory>/<role>.params.yaml`` for each role; return their paths."""
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    all_params = node_parameters(values)
    out = {}
    for role in roles:
        path = d / f"{role}.params.yaml"
        path.write_text(params_yaml(all_params[role]))
        out[role] = path
    return out


__all__ = ["ROLES", "initial_parameters", "initial_gimbal_parameters", "node_parameters",
           "params_yaml", "write_params_files"]
