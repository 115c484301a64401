"""Named values that the INS and the analytic error model both speak (ROS-free).

They live here, below both, because neither package may import the other
(``tests/test_architecture.py``): the INS reads ``ins.vertical`` and fills
``NavSatFix.position_covariance_type``; the analytic model takes the same vertical mode
and says which covariance type it produces.
"""
from __future__ import annotations

#: ``ins.vertical``: height held to the site reference (a moored ship), vertical
#: velocity zero (default).
VERTICAL_HOLD = "hold"
#: ``ins.vertical``: free-inertial vertical channel (diverges with a time constant of
#: about 9.5 min).
VERTICAL_FREE = "free"
#: Every ``ins.vertical`` mode.
VERTICAL_MODES: tuple[str, ...] = (VERTICAL_HOLD, VERTICAL_FREE)

#: ``sensor_msgs/NavSatFix.position_covariance_type`` (the message's constants, mirrored
#: so ROS-free code can use them): no covariance known.
COVARIANCE_TYPE_UNKNOWN = 0
#: An approximation of the covariance.
COVARIANCE_TYPE_APPROXIMATED = 1
#: The diagonal is known exactly.
COVARIANCE_TYPE_DIAGONAL_KNOWN = 2
#: The full matrix is known exactly.
COVARIANCE_TYPE_KNOWN = 3

__all__ = ["VERTICAL_HOLD", "VERTICAL_FREE", "VERTICAL_MODES", "COVARIANCE_TYPE_UNKNOWN",
           "COVARIANCE_TYPE_APPROXIMATED", "COVARIANCE_TYPE_DIAGONAL_KNOWN",
           "COVARIANCE_TYPE_KNOWN"]
