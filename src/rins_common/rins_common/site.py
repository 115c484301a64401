"""The vehicle's site: a moored, level vehicle heading east (ROS-free)."""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .config import Key, Section, parse
from .units import DEG

SECTION = Section("site", (
    Key("latitude_deg", 36.0, "geodetic latitude (WGS-84) of the moored vehicle [deg]",
        lo=-90.0, hi=90.0),
    Key("longitude_deg", 127.0, "longitude of the moored vehicle [deg]", lo=-180.0, hi=360.0),
    Key("height_m", 0.0, "height above the WGS-84 ellipsoid [m]", lo=-1000.0, hi=20000.0),
), doc="Where the vehicle is moored: level, heading east, at rest on the Earth.")


@dataclass(frozen=True)
class Site:
    """Geodetic position of the moored vehicle.

    The vehicle frame base_link (x forward, y left, z up) heads east, so
    ``rot_n_vehicle`` (vehicle -> ENU) is the identity: IMU axes at gimbal zero
    are x = E, y = N, z = U (the paper's attitude "A").
    """

    latitude_deg: float = 36.0
    longitude_deg: float = 127.0
    height_m: float = 0.0

    @property
    def lat_rad(self) -> float:
        return self.latitude_deg * DEG

    @property
    def lon_rad(self) -> float:
        return self.longitude_deg * DEG

    @property
    def rot_n_vehicle(self) -> NDArray:
        """Quaternion vehicle -> ENU (identity: level, heading east)."""
        return np.array([0.0, 0.0, 0.0, 1.0])

    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | None, prefix: str = "site") -> Site:
        return cls(**parse(SECTION, data, prefix))
