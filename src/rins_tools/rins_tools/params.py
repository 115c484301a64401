"""ROS parameters files of the nodes of a run, from a resolved scenario (ROS-free).

Each node declares the scenario keys it needs as parameters (``rins_common.ros_params``);
the names are the dotted keys, so a parameters file nests them like the scenario YAML:

========== =============================================================================
node       parameters
========== =============================================================================
turntable  ``turntable.*`` (prefixed), ``rate_hz`` = ``imu.rate_hz`` (gimbal at the IMU
           stamps)
imu_sim    the ``imu.*`` keys without their prefix (``rate_hz``, ``gyro.bias_deg_h``, ...),
           ``site.*``, ``turntable.*`` (the same motion), ``output_rate_hz`` =
           ``ins.output_rate_hz`` (truth at the INS output stamps)
ins        the ``ins.*`` keys without their prefix, ``site.*``
========== =============================================================================

Every node also gets ``use_sim_time: true``. The files use the ``/**`` wildcard, so they
apply whatever the node's name.
"""
from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

#: Node roles of a run, in start order.
ROLES: tuple[str, ...] = ("turntable", "imu", "ins")


def _plain(value: Any) -> Any:
    """Parameter values ROS accepts: tuples to lists, numbers as they are, None dropped."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items() if v is not None}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def node_parameters(values: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """Nested parameters of each node role from the scenario's validated ``values``
    (``Scenario.values``: sections ``site``, ``turntable``, ``imu``, ``ins``)."""
    site = _plain(values["site"])
    turntable = _plain(values["turntable"])
    imu = _plain(values["imu"])
    ins = _plain(values["ins"])
    return {
        "turntable": {"turntable": turntable, "rate_hz": float(imu["rate_hz"]),
                      "use_sim_time": True},
        "imu": {**imu, "site": site, "turntable": turntable,
                "output_rate_hz": float(ins["output_rate_hz"]), "use_sim_time": True},
        "ins": {**ins, "site": site, "use_sim_time": True},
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


__all__ = ["ROLES", "node_parameters", "params_yaml", "write_params_files"]
