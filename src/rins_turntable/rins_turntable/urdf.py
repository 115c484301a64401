"""The gimbal's URDF (ROS-free): where it is installed and its text.

The file is ``urdf/rins_gimbal.urdf`` of this package, installed to
``share/rins_turntable/urdf/`` (setup.py), so ``ros2 run robot_state_publisher`` or any
tool that reads a package's share directory finds it; the turntable node publishes the
same text, latched, on ``/robot_description``.
"""
from __future__ import annotations

from pathlib import Path

from rins_common.errors import UserError

URDF_FILE = "rins_gimbal.urdf"


def urdf_path() -> Path:
    """The URDF file: the installed copy when the package is in an ament index, else the
    source tree's (a ``--symlink-install`` build links one to the other)."""
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
        try:
            installed = Path(get_package_share_directory("rins_turntable")) / "urdf" / URDF_FILE
            if installed.is_file():
                return installed
        except PackageNotFoundError:
            pass
    except ImportError:
        pass
    return Path(__file__).resolve().parents[1] / "urdf" / URDF_FILE


def gimbal_urdf() -> str:
    """The URDF text of the gimbal (joints ``rins_outer``, ``rins_inner``)."""
    path = urdf_path()
    try:
        return path.read_text()
    except OSError as exc:
        raise UserError(f"gimbal URDF {str(path)!r} cannot be read ({exc.strerror})") from None


__all__ = ["URDF_FILE", "urdf_path", "gimbal_urdf"]
