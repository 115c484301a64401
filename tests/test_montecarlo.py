"""End to end: ``montecarlo`` on the embedded cluster, on an external one that loses a
worker mid-study (kill -9), and through Ctrl-C and --resume: the same numbers every time.

The external cluster is what a user starts: ``dask scheduler`` and two ``dask worker``
processes (from .venv/bin, in the test's environment, which is the rins environment),
on localhost; the study is the command line in its own process. Every process started
here is stopped at the end, and the test checks none is left.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import psutil
import pyarrow.parquet as pq
import pytest

#: The study: navgrade's every error term and noise, 12 runs of 6 h at 20 Hz (about
#: 0.5-1 s each), long enough to kill a worker or press Ctrl-C in the middle.
STUDY = ["--scenario", "navgrade", "--duration", "6h", "--set", "imu.rate_hz=20", "--runs", "12",
         "--seed", "2024"]
BIN = Path(sys.executable).parent

#: Runs the command through the CLI once it is registered there, else through the
#: command module with the CLI's scenario options (the same argparse namespace).
DRIVER = """
import argparse, signal, sys
# as a terminal starts a command: Ctrl-C delivered and raising KeyboardInterrupt (a
# disposition or mask inherited from the test process, whose earlier tests start ROS
# contexts and clusters in-process, must not decide it)
signal.pthread_sigmask(signal.SIG_UNBLOCK, [signal.SIGINT])
signal.signal(signal.SIGINT, signal.default_int_handler)
from rins_tools import cli
from rins_common.errors import UserError
command, argv = sys.argv[1], sys.argv[2:]
parser = cli.build_parser()
choices = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices
if command in choices:
    sys.exit(cli.main([command, *argv]))
mod = __import__(f"rins_tools.commands.{command}", fromlist=["cmd"])
p = argparse.ArgumentParser(prog=f"rins {command}")
p.add_argument("--scenario"); p.add_argument("--duration")
p.add_argument("--set", action="append", default=[], dest="overrides")
mod.add_arguments(p)
try:
    sys.exit(getattr(mod, f"cmd_{command}")(p.parse_args(argv)))
except UserError as exc:
    print(f"rins: error: {exc}", file=sys.stderr); sys.exit(2)
except KeyboardInterrupt:
    print("rins: interrupted", file=sys.stderr); sys.exit(130)
"""


def rins(*args: str, **popen) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", DRIVER, *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **popen)


def finish(proc: subprocess.Popen, timeout_s: float = 180.0) -> tuple[int, str, str]:
    out, err = proc.communicate(timeout=timeout_s)
    return proc.returncode, out, err


def results(out: Path) -> tuple[dict, dict, dict]:
    """Summary (without the wall times and the engine), runs and series tables."""
    s = json.loads((out / "summary.json").read_text())
    for key in ("wall_s", "engine", "run_wall_s", "run_cpu_s"):
        s.pop(key)
    runs = pq.read_table(out / "runs").sort_by([("run", "ascending")]).drop(["wall_s", "cpu_s", "worker"])
    series = pq.read_table(out / "series").sort_by([("run", "ascending"), ("t_s", "ascending")])
    return s, runs.to_pydict(), series.to_pydict()


def _nan_as_text(x):
    """NaN (a checkpoint inside the self-alignment has no error) as a string, so that
    equal results compare equal (NaN != NaN)."""
    if isinstance(x, dict):
        return {k: _nan_as_text(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_nan_as_text(v) for v in x]
    return "nan" if isinstance(x, float) and x != x else x


def count_runs(out: Path) -> int:
    d = out / "runs"
    return len([f for f in d.glob("p*.parquet")]) if d.is_dir() else 0


def stop(procs: list[subprocess.Popen]) -> None:
    for p in procs:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGTERM)
    for p in procs:
        try:
            p.wait(timeout=15)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait(timeout=5)


def descendants(pid: int) -> list[psutil.Process]:
    try:
        return psutil.Process(pid).children(recursive=True)
    except psutil.NoSuchProcess:
        return []


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The study on the embedded cluster, 2 workers."""
    out = tmp_path_factory.mktemp("embedded") / "mc"
    code, stdout, stderr = finish(rins("montecarlo", *STUDY, "--workers", "2", "--out", str(out)))
    assert code == 0, stderr
    assert "montecarlo navgrade: 12 run(s)" in stdout
    return results(out)


@pytest.fixture
def external_cluster(tmp_path):
    """``dask scheduler`` and two ``dask worker`` processes on localhost (each in its
    own session, so that it and its children are stopped as a group)."""
    sched_file = tmp_path / "scheduler.json"
    logs = {name: open(tmp_path / f"{name}.log", "w") for name in ("scheduler", "w1", "w2")}
    common = {"start_new_session": True, "stdout": subprocess.DEVNULL}
    procs = [subprocess.Popen([str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", "0",
                               "--no-dashboard", "--scheduler-file", str(sched_file)],
                              stderr=logs["scheduler"], **common)]
    try:
        deadline = time.monotonic() + 60
        while not sched_file.is_file() and time.monotonic() < deadline:
            time.sleep(0.1)
        address = json.loads(sched_file.read_text())["address"]
        for name in ("w1", "w2"):
            procs.append(subprocess.Popen(
                [str(BIN / "dask"), "worker", address, "--nthreads", "1", "--nworkers", "1",
                 "--no-dashboard", "--name", name, "--host", "127.0.0.1"],
                stderr=logs[name], **common))
        from distributed import Client
        with Client(address, timeout=30) as client:
            client.wait_for_workers(2, timeout=60)
        yield address, procs, tmp_path
    finally:
        children = [d for p in procs for d in descendants(p.pid)]   # e.g. the nannies' workers
        stop(procs)
        for f in logs.values():
            f.close()
        assert all(p.poll() is not None for p in procs)
        _, alive = psutil.wait_procs(children, timeout=15)
        for c in alive:
            c.kill()
        assert not alive, f"left behind: {alive}"


def kill_a_busy_worker(address: str, out: Path, timeout_s: float = 120.0) -> int:
    """kill -9 the process of a worker that is running a run, once a run has finished."""
    from distributed import Client

    with Client(address, timeout=30) as client:
        pids = client.run(os.getpid)
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if count_runs(out) >= 1:
                busy = [w for w, keys in client.processing().items()
                        if any(str(k).startswith("rins-run-") for k in keys)]
                if busy:
                    os.kill(pids[busy[0]], signal.SIGKILL)
                    return pids[busy[0]]
            time.sleep(0.02)
    raise AssertionError("no worker was busy with a run while the study ran")


def test_external_cluster_losing_a_worker_gives_the_embedded_numbers(reference, external_cluster):
    address, procs, tmp = external_cluster
    out = tmp / "mc"
    study = rins("montecarlo", *STUDY, "--scheduler", address, "--out", str(out))
    killed = kill_a_busy_worker(address, out)
    code, stdout, stderr = finish(study)
    assert code == 0, stderr
    assert f"on {address} (2 workers)" in stdout
    assert not psutil.pid_exists(killed) or psutil.Process(killed).status() == psutil.STATUS_ZOMBIE
    s, runs, series = results(out)
    ref_s, ref_runs, ref_series = reference
    assert s == ref_s and runs == ref_runs
    for key, values in ref_series.items():        # exactly: the same code on the same seeds
        assert np.array_equal(np.asarray(series[key]), np.asarray(values), equal_nan=True), key
    # the nanny saw its worker die and restarted it: its run cost a retry, not a result
    logs = (tmp / "w1.log").read_text() + (tmp / "w2.log").read_text()
    assert f"Worker process {killed} was killed by signal 9" in logs, logs[-2000:]


def test_ctrl_c_stops_the_cluster_and_resume_finishes_with_the_same_numbers(reference, tmp_path):
    out = tmp_path / "mc"
    study = rins("montecarlo", *STUDY, "--workers", "2", "--out", str(out),
                 start_new_session=True)
    deadline = time.monotonic() + 120
    while count_runs(out) < 2 and time.monotonic() < deadline and study.poll() is None:
        time.sleep(0.05)
    children = descendants(study.pid)
    assert children, "the embedded cluster's worker processes"
    os.killpg(study.pid, signal.SIGINT)               # what a terminal's Ctrl-C does
    code, _, stderr = finish(study, 60)
    parent = (signal.getsignal(signal.SIGINT), signal.pthread_sigmask(signal.SIG_BLOCK, []))
    assert code == 130, f"{stderr}\n(test process: SIGINT handler, blocked set {parent})"
    assert "interrupted" in stderr and "--resume" in stderr
    psutil.wait_procs(children, timeout=10)
    assert not [c for c in children if c.is_running() and c.status() != psutil.STATUS_ZOMBIE]
    done = count_runs(out)
    assert 2 <= done < 12
    pq.read_table(out / "runs")                        # what finished is readable
    code, stdout, stderr = finish(rins("montecarlo", *STUDY, "--workers", "2", "--out", str(out),
                                       "--resume"))
    assert code == 0, stderr
    s, runs, series = results(out)
    assert _nan_as_text((s, runs, series)) == _nan_as_text(reference)
