"""./rins sets itself up, and a missing prerequisite stops it with one sentence (exit 2).

The failure cases run a copy of ./rins in an empty sandbox "checkout", so they never touch
the real .venv; all but the network case stop before creating anything.
"""
from __future__ import annotations

import os
import pathlib
import shutil
import subprocess
import sys
import time

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
BASE_PYTHON = getattr(sys, "_base_executable", sys.executable)
# Everything ./rins calls besides python and the build tools.
TOOLS = ("bash", "env", "readlink", "dirname", "cat", "sha256sum", "cut", "grep", "mkdir", "flock",
         "rm", "find", "sort", "sed", "paste", "head", "date", "sleep", "kill", "touch")


@pytest.fixture
def sandbox(tmp_path):
    repo = tmp_path / "repo"
    (repo / "tools").mkdir(parents=True)
    shutil.copy2(ROOT / "rins", repo / "rins")
    shutil.copy2(ROOT / "requirements.lock", repo / "requirements.lock")
    shutil.copy2(ROOT / "tools" / "fix_wheel_cmake.py", repo / "tools" / "fix_wheel_cmake.py")
    return repo


def _path_without(tmp_path: pathlib.Path, *missing: str) -> str:
    """A PATH with the usual tools and compilers, minus ``missing``."""
    fake = tmp_path / "bin"
    fake.mkdir()
    for tool in TOOLS + ("cmake", "cc", "gcc", "c++", "g++", "python3"):
        found = BASE_PYTHON if tool == "python3" else shutil.which(tool)
        if tool not in missing and found:
            (fake / tool).symlink_to(found)
    return str(fake)


def _rins(repo, env_updates, *args, timeout=120):
    env = {k: v for k, v in os.environ.items() if not k.startswith(("CC", "CXX"))}
    env.update(env_updates)
    env.setdefault("RINS_PYTHON", BASE_PYTHON)
    return subprocess.run([str(repo / "rins"), *args], env=env, capture_output=True, text=True,
                          timeout=timeout)


def _one_sentence(proc, *fragments):
    assert proc.returncode == 2, proc.stderr
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith("rins: cannot "), proc.stderr
    for fragment in fragments:
        assert fragment in last, last
    # no pip or CMake output: only the stage lines before the one sentence
    assert all(line.startswith("rins: ") for line in proc.stderr.strip().splitlines()), proc.stderr
    return last


def test_no_python(sandbox):
    proc = _rins(sandbox, {"RINS_PYTHON": "/nonexistent/python3"})
    _one_sentence(proc, "'/nonexistent/python3' was not found", "Python 3.11 to 3.13")
    assert not (sandbox / ".venv").exists()


def test_python_too_old(sandbox, tmp_path):
    fake = tmp_path / "python3.9"
    fake.write_text('#!/bin/sh\ncase "$2" in *print*) echo 3.9 ;; *) exit 1 ;; esac\n')
    fake.chmod(0o755)
    proc = _rins(sandbox, {"RINS_PYTHON": str(fake)})
    _one_sentence(proc, "is Python 3.9, but rins needs Python 3.11 to 3.13")


def test_no_cmake(sandbox, tmp_path):
    proc = _rins(sandbox, {"PATH": _path_without(tmp_path, "cmake")})
    _one_sentence(proc, "cmake was not found")
    assert not (sandbox / ".venv").exists()


def test_no_c_compiler(sandbox, tmp_path):
    proc = _rins(sandbox, {"PATH": _path_without(tmp_path, "cc", "gcc")})
    _one_sentence(proc, "no C compiler was found")


def test_no_cxx_compiler(sandbox):
    proc = _rins(sandbox, {"CXX": "/nonexistent/g++"})
    _one_sentence(proc, "no C++ compiler was found", "CXX=/nonexistent/g++")


def test_no_network_to_the_index(sandbox):
    proc = _rins(sandbox, {"PIP_INDEX_URL": "http://127.0.0.1:9/simple", "PIP_RETRIES": "0",
                           "PIP_FIND_LINKS": ""}, timeout=300)
    _one_sentence(proc, "no network access to the Python package index (http://127.0.0.1:9/simple)",
                  "log/rins-setup.log")
    assert "Connection refused" in (sandbox / "log" / "rins-setup.log").read_text()
    assert not (sandbox / ".venv" / ".rins-installed").exists(), "a failed set-up is redone next time"


def test_warm_start_is_quick():
    """The real checkout is set up (we run inside it): a second call does no set-up work."""
    start = time.monotonic()
    proc = subprocess.run([str(ROOT / "rins"), "--help"], capture_output=True, text=True, timeout=300)
    elapsed = time.monotonic() - start
    assert proc.returncode == 0, proc.stderr
    assert "usage: rins" in proc.stdout
    if "rins: building workspace" not in proc.stderr:  # someone may be editing src/ right now
        assert elapsed < 10.0, f"warm start took {elapsed:.1f} s"
