"""Fixtures of the end-to-end tests (tests/).

``ros_domain``: a private ROS_DOMAIN_ID, reserved with a lock file under /tmp so that
parallel test runs never share one, and ``env``, the environment for subprocesses on it
(ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST). The logic lives in ``rins_tools.domain`` so the
orchestrator of ``./rins run`` uses the same.
"""
from __future__ import annotations

import os
import pathlib

import pytest

from rins_tools.testing import RosDomain, ros_context, ros_domain  # noqa: F401  (fixtures)

REPO_ROOT = pathlib.Path(os.environ.get("RINS_ROOT", pathlib.Path(__file__).resolve().parents[1]))


@pytest.fixture
def repo_root() -> pathlib.Path:
    """The repository root (where ./rins, src/ and install/ are)."""
    return REPO_ROOT
