"""Private ROS domains: a reserved id is never handed out twice, across processes too,
and is free again once released (or once its holder dies)."""
from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

from rins_common.domain import DOMAIN_IDS, acquire_domain, domain_env, release_domain


def test_ids_are_unique_while_held(tmp_path):
    held = [acquire_domain(lock_dir=str(tmp_path), candidates=(11, 12, 13)) for _ in range(3)]
    assert sorted(d for d, _ in held) == [11, 12, 13]
    with pytest.raises(RuntimeError, match="no free ROS domain id among 11..13"):
        acquire_domain(lock_dir=str(tmp_path), candidates=(11, 12, 13))
    release_domain(held[1][1])
    domain_id, handle = acquire_domain(lock_dir=str(tmp_path), candidates=(11, 12, 13))
    assert domain_id == held[1][0]
    for _, h in held + [(domain_id, handle)]:
        release_domain(h)


def test_another_process_holding_a_domain_blocks_it(tmp_path):
    holder = subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(f"""
            import sys
            from rins_common.domain import acquire_domain
            domain_id, handle = acquire_domain(lock_dir={str(tmp_path)!r}, candidates=(42,))
            print(domain_id, flush=True)
            sys.stdin.read()  # hold until the parent closes stdin
        """)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "42"
        with pytest.raises(RuntimeError):
            acquire_domain(lock_dir=str(tmp_path), candidates=(42,))
    finally:
        holder.stdin.close()
        holder.wait(timeout=30)
    domain_id, handle = acquire_domain(lock_dir=str(tmp_path), candidates=(42,))
    assert domain_id == 42
    release_domain(handle)


def test_default_candidates_and_env():
    assert DOMAIN_IDS[0] == 1 and DOMAIN_IDS[-1] == 101 and 0 not in DOMAIN_IDS
    env = domain_env(7, base={"PATH": "/bin", "ROS_LOCALHOST_ONLY": "1"})
    assert env == {"PATH": "/bin", "ROS_DOMAIN_ID": "7", "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
