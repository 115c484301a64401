"""Unit constants, defined once for the whole project.

Multiply a value in the named unit by the constant to get SI; divide to go back.
Example: ``bias_rad_s = bias_deg_h * DEG_H``.
"""
from __future__ import annotations

import math

#: Standard gravity used to define micro-g [m/s^2] (CGPM 1901).
G0: float = 9.80665

DEG: float = math.pi / 180.0
"""Radians per degree."""
ARCSEC: float = DEG / 3600.0
"""Radians per arc second."""
ARCMIN: float = DEG / 60.0
"""Radians per arc minute."""
HOUR: float = 3600.0
"""Seconds per hour."""
DAY: float = 86400.0
"""Seconds per day."""
DEG_S: float = DEG
"""rad/s per deg/s."""
DEG_H: float = DEG / HOUR
"""rad/s per deg/h."""
DEG_RTH: float = DEG / math.sqrt(HOUR)
"""rad/sqrt(s) per deg/sqrt(h) (angle random walk)."""
DEG_H_RTH: float = DEG_H / math.sqrt(HOUR)
"""rad/s/sqrt(s) per deg/h/sqrt(h) (rate random walk)."""
PPM: float = 1e-6
"""Dimensionless per part-per-million."""
PERCENT: float = 1e-2
"""Dimensionless per percent."""
UG: float = 1e-6 * G0
"""m/s^2 per micro-g."""
UG_RTHZ: float = UG
"""m/s^2/sqrt(Hz) = m/s/sqrt(s) per ug/sqrt(Hz) (velocity random walk)."""
MM_S: float = 1e-3
"""m/s per mm/s."""
NMI: float = 1852.0
"""Metres per international nautical mile."""
KNOT: float = NMI / HOUR
"""m/s per knot (one nautical mile per hour)."""
NS: int = 1_000_000_000
"""Nanoseconds per second (integer: stamps are exact integer nanoseconds)."""
