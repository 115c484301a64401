"""Private ROS domains: pick a ROS_DOMAIN_ID no other rins process on this machine uses.

Each candidate id has a lock file ``<tmp>/rins-ros-domain-<id>.lock``; holding an
exclusive ``flock`` on it reserves the id. The lock goes away with the holder (even when
it is killed), so a crashed run never leaks a domain. Used by the orchestrator of
``./rins run`` (``rins_tools.graph.session``) and by the tests (fixture ``ros_domain`` of
the repository's ``conftest.py``), so it lives below both (ROS-free, stdlib only).
"""
from __future__ import annotations

import fcntl
import os
import random
import tempfile
from typing import IO

#: Candidate ids. 0 (the default everybody uses) is avoided; 101 is the highest id whose
#: DDS ports stay below the Linux ephemeral port range with the default port mapping.
DOMAIN_IDS: tuple[int, ...] = tuple(range(1, 102))


def _lock_path(domain_id: int, lock_dir: str | None = None) -> str:
    return os.path.join(lock_dir or tempfile.gettempdir(), f"rins-ros-domain-{domain_id}.lock")


def acquire_domain(lock_dir: str | None = None,
                   candidates: tuple[int, ...] = DOMAIN_IDS) -> tuple[int, IO[str]]:
    """Reserve a free ROS domain id.

    Returns
    -------
    (domain_id, lock_handle)
        Keep ``lock_handle`` open as long as the domain is in use; close it (or call
        :func:`release_domain`) to free the id. Child processes do not inherit it.

    Raises
    ------
    RuntimeError
        When every candidate id is taken.
    """
    order = list(candidates)
    start = random.SystemRandom().randrange(len(order))  # spread parallel callers
    for domain_id in order[start:] + order[:start]:
        path = _lock_path(domain_id, lock_dir)
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o666)
        except OSError:
            continue  # e.g. a lock file of another user that we may not open
        handle = os.fdopen(fd, "r+")
        try:
            fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        handle.seek(0)
        handle.truncate()
        handle.write(f"{os.getpid()}\n")
        handle.flush()
        return domain_id, handle
    raise RuntimeError(f"no free ROS domain id among {candidates[0]}..{candidates[-1]} "
                       f"(lock files {_lock_path(candidates[0], lock_dir)} ...)")


def release_domain(handle: IO[str]) -> None:
    """Free a domain reserved by :func:`acquire_domain`."""
    if not handle.closed:
        handle.close()


def domain_env(domain_id: int, base: dict[str, str] | None = None) -> dict[str, str]:
    """Environment for processes on ``domain_id`` with localhost-only discovery."""
    env = dict(os.environ if base is None else base)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.pop("ROS_LOCALHOST_ONLY", None)  # deprecated in Jazzy; would warn
    return env
