"""The vehicle's site: a moored, level vehicle heading east (ROS-free)."""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import earth
from .config import Key, Section, parse
from .gravity_field import SECTION as GRAVITY_SECTION
from .gravity_field import GravityConfig
from .rotation import dcm_to_quat, quat_to_dcm
from .units import DEG

SECTION = Section("site", (
    Key("latitude_deg", 36.0, "geodetic latitude (WGS-84) of the moored vehicle [deg]",
        lo=-90.0, hi=90.0),
    Key("longitude_deg", 127.0, "longitude of the moored vehicle [deg]", lo=-180.0, hi=360.0),
    Key("height_m", 0.0, "height above the WGS-84 ellipsoid [m]", lo=-1000.0, hi=20000.0),
    GRAVITY_SECTION,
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
    #: the actual gravity field of the truth (``site.gravity.*``; normal by default)
    gravity: GravityConfig = field(default_factory=GravityConfig)

    def __post_init__(self) -> None:
        # parsed scenario values carry the sub-section as a mapping
        if isinstance(self.gravity, Mapping):
            object.__setattr__(self, "gravity", GravityConfig.from_values(self.gravity))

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

    def pose_in_map(self, lat_rad: ArrayLike, lon_rad: ArrayLike, height_m: ArrayLike,
                    rot_n_body: ArrayLike) -> tuple[NDArray, NDArray]:
        """A body's pose in ``map``, the ENU frame fixed at this site (REP-105).

        Parameters
        ----------
        lat_rad, lon_rad, height_m : (N,)
            The body's geodetic position.
        rot_n_body : (N, 4)
            Its attitude, body -> local ENU at its position.

        Returns
        -------
        pos_map : (N, 3)
            Position in ``map`` [m] (:func:`rins_common.earth.map_pose`).
        rot_map_body : (N, 4)
            Attitude body -> ``map`` (the local ENU attitude turned by the meridian
            convergence between the site and the body).
        """
        rot_n_body = np.reshape(rot_n_body, (-1, 4))
        lat, lon, h = (np.broadcast_to(np.asarray(v, float), rot_n_body.shape[:1])
                       for v in (lat_rad, lon_rad, height_m))
        pos, dcm_map_n = earth.map_pose(self.lat_rad, self.lon_rad, self.height_m, lat, lon, h)
        return pos, dcm_to_quat(dcm_map_n @ quat_to_dcm(rot_n_body))

    def earth_to_map(self) -> tuple[NDArray, NDArray]:
        """``(pos_earth (3,), rot_earth_map (4,))``: the ``map`` origin in ECEF [m] and the
        rotation of ``map`` (ENU at the site) axes into ECEF, the static ``earth -> map``."""
        return (earth.position_ecef(self.lat_rad, self.lon_rad, self.height_m),
                dcm_to_quat(earth.dcm_earth_n(self.lat_rad, self.lon_rad)))

    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | None, prefix: str = "site") -> Site:
        v = parse(SECTION, data, prefix)
        return cls(gravity=GravityConfig.from_values(v.pop("gravity"), f"{prefix}.gravity"), **v)
