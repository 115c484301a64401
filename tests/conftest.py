"""Fixtures of the end-to-end tests (tests/): ``repo_root``. ``ros_domain`` and
``ros_context`` (a private ROS domain, an rclpy context on one) come from the repository's
root ``conftest.py``, which applies to every test directory."""
from __future__ import annotations

import os
import pathlib

import pytest

REPO_ROOT = pathlib.Path(os.environ.get("RINS_ROOT", pathlib.Path(__file__).resolve().parents[1]))


@pytest.fixture
def repo_root() -> pathlib.Path:
    """The repository root (where ./rins, src/ and install/ are)."""
    return REPO_ROOT
