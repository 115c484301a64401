"""pytest helpers shared by the tests of every package (import the fixtures you need
into a ``conftest.py``: ``from rins_tools.testing import ros_domain``)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator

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
