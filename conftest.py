"""Fixtures of every test of the repository (pytest loads this file from the rootdir for
each of pytest.ini's testpaths: the packages' test/ directories and tests/).

``ros_domain``: a private ROS_DOMAIN_ID, reserved with a lock file under /tmp so that
parallel test runs never share one (:mod:`rins_common.domain`, the same reservation the
orchestrator of ``./rins run`` uses), and ``env``, the environment for subprocesses on it
(ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST). ``ros_context``: an rclpy ``Context`` on such a
domain, for node tests in the test process itself. Plain helpers (``spin_until``,
``header_stamp_ns``) are in :mod:`rins_common.testing`.
"""
from __future__ import annotations

from collections.abc import Iterator

import pytest

from rins_common.domain import acquire_domain, domain_env, release_domain
from rins_common.testing import RosDomain


@pytest.fixture
def ros_domain() -> Iterator[RosDomain]:
    """A private ROS_DOMAIN_ID (flock-reserved, never shared by parallel runs) and a copy
    of the environment with it and ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, for
    ``subprocess`` calls: ``subprocess.run([...], env=ros_domain.env)``."""
    domain_id, handle = acquire_domain()
    try:
        yield RosDomain(domain_id=domain_id, env=domain_env(domain_id))
    finally:
        release_domain(handle)


@pytest.fixture
def ros_context(ros_domain, monkeypatch):
    """A private rclpy ``Context`` on a private, localhost-only domain, for node tests
    in the test process itself (``rclpy.create_node(..., context=ros_context)``)."""
    import rclpy
    from rclpy.context import Context

    for k, v in ros_domain.env.items():
        if k.startswith("ROS_"):
            monkeypatch.setenv(k, v)
    monkeypatch.delenv("ROS_LOCALHOST_ONLY", raising=False)
    context = Context()
    rclpy.init(context=context, domain_id=ros_domain.domain_id)
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)
