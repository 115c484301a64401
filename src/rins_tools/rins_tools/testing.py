"""pytest helpers shared by the tests of every package (import the fixtures you need
into a ``conftest.py``: ``from rins_tools.testing import ros_domain``)."""
from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import pytest

from rins_tools.domain import acquire_domain, domain_env, release_domain


@dataclass(frozen=True)
class RosDomain:
    """A reserved private ROS domain and the environment for processes on it."""

    domain_id: int
    env: dict[str, str]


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


def spin_until(executor, predicate, timeout_s: float = 30.0, step_s: float = 0.02) -> bool:
    """Spin ``executor`` until ``predicate()`` holds or ``timeout_s`` of wall time passes;
    return the predicate's last value (tests assert on it)."""
    import time

    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if predicate():
            return True
        executor.spin_once(timeout_sec=step_s)
    return predicate()


def stamp_ns(msg) -> int:
    """``header.stamp`` of a message as integer nanoseconds."""
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
