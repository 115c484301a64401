"""Plain helpers for the tests of every package (no pytest here: this is a runtime
package). The fixtures built on them (``ros_domain``, ``ros_context``) are in the
repository's root ``conftest.py``, which pytest applies to every test directory."""
from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from .units import NS


@dataclass(frozen=True)
class RosDomain:
    """A reserved private ROS domain and the environment for processes on it."""

    domain_id: int
    env: dict[str, str]


def spin_until(executor: Any, predicate: Callable[[], bool], timeout_s: float = 30.0,
               step_s: float = 0.02) -> bool:
    """Spin ``executor`` until ``predicate()`` holds or ``timeout_s`` of wall time passes;
    return the predicate's last value (tests assert on it)."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if predicate():
            return True
        executor.spin_once(timeout_sec=step_s)
    return predicate()


def header_stamp_ns(msg: Any) -> int:
    """``header.stamp`` of a (deserialized) message as integer nanoseconds."""
    return msg.header.stamp.sec * NS + msg.header.stamp.nanosec


__all__ = ["RosDomain", "spin_until", "header_stamp_ns"]
