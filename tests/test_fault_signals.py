"""Fault suite, part 3: crashes and signals during ``./rins run`` lose nothing.

Every test starts the real orchestrator (``python -m rins_tools.cli run``, the code behind
``./rins run``) as a subprocess with a unique marker in its environment,
``RINS_FAULT_TAG``, which every process of the run inherits: scanning ``/proc/*/environ``
for it finds the orchestrator, the nodes and anything they started, whatever session or
process group they put themselves in, without psutil. After each test no process with
the marker may be left.

* ``kill -9`` of a node mid-run: the orchestrator exits 1 within seconds naming the
  node; the bag is readable (recovered when the recorder was the victim) and holds the
  IMU stream without a hole up to the crash.
* SIGINT / SIGTERM to the orchestrator: a clean stop (exit 128 + signal), the bag
  finalised (metadata.yaml, summary.json, readable), nothing released was lost.
* Two runs at once: separate private ROS domains, no cross-talk, both correct (the
  same numbers as ``./rins batch`` of the same scenario).
* Determinism: the same scenario and seed twice give bit-identical payloads on
  /rins/ins/error and /rins/ins/fix (and /rins/imu/data_raw).

Runs use a 20 Hz IMU and short durations. The fast subset (kill -9 of the INS, SIGINT)
runs in CI; the rest is marked slow: ``./rins test -m slow -k fault``.
"""
from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

pytest.importorskip("rclpy")
pytest.importorskip("rins_msgs.msg")  # built by ./rins (colcon)

from rins_common import topics as T
from rins_common.timing import sample_times_ns
from rins_common.units import NS
from rins_tools.bag import Bag

pytestmark = pytest.mark.ros

RATE_HZ = 20.0
CLI = [sys.executable, "-m", "rins_tools.cli"]
#: Wall seconds the orchestrator may take to notice a dead node, stop the rest, close
#: (or recover) the bag and exit. It polls its children every 0.1 s and gives each
#: node 5 s to stop; the report plots come on top. A liveness bound, not a benchmark.
EXIT_AFTER_FAULT_S = 30.0
#: Wall seconds for start-up (four Python processes on a loaded machine) and a run.
START_S = 120.0


def _needs_run() -> None:
    import importlib.util
    if importlib.util.find_spec("rins_tools.commands.run") is None:
        pytest.skip("./rins run is not implemented yet")


class Run:
    """One ``rins run`` in a subprocess, marked so that its processes can be found."""

    def __init__(self, tmp_path: Path, *args: str, duration: str = "60s", speed: str = "4",
                 name: str = "run") -> None:
        _needs_run()
        self.tag = uuid.uuid4().hex
        self.bag = tmp_path / f"{name}-bag"
        self.err_path = tmp_path / f"{name}.stderr"
        self.out_path = tmp_path / f"{name}.stdout"
        env = dict(os.environ, RINS_FAULT_TAG=self.tag)
        env.pop("ROS_DOMAIN_ID", None)   # each run picks its own private domain
        cmd = [*CLI, "run", "--duration", duration, "--set", f"imu.rate_hz={RATE_HZ:g}",
               "--speed", speed, "--bag", str(self.bag), *args]
        self._err = open(self.err_path, "w")
        self._out = open(self.out_path, "w")
        self.proc = subprocess.Popen(cmd, env=env, stdout=self._out, stderr=self._err,
                                     stdin=subprocess.DEVNULL, start_new_session=True)

    # -- looking at it
    def processes(self) -> dict[int, str]:
        """Live processes of this run (the marker in their environment): pid -> cmdline."""
        marker = f"RINS_FAULT_TAG={self.tag}".encode()
        found = {}
        for d in Path("/proc").iterdir():
            if not d.name.isdigit():
                continue
            try:
                if marker not in (d / "environ").read_bytes().split(b"\0"):
                    continue
                if (d / "stat").read_text().rsplit(")", 1)[1].split()[0] == "Z":
                    continue   # a zombie has exited; its parent has yet to reap it
                found[int(d.name)] = (d / "cmdline").read_bytes().replace(b"\0", b" ").decode()
            except OSError:
                continue
        return found

    def pid_of(self, executable: str) -> int:
        """The process running ``executable`` (a console script name)."""
        pids = [pid for pid, cmd in self.processes().items()
                if any(Path(a).name == executable for a in cmd.split()[:2])]
        assert len(pids) == 1, (executable, self.processes())
        return pids[0]

    @property
    def stderr(self) -> str:
        self._err.flush()
        return self.err_path.read_text(errors="replace")

    def wait_mid_run(self, min_sim_s: float = 2.0) -> float:
        """Wait for a progress line at simulated time >= ``min_sim_s``; return it."""
        end = time.monotonic() + START_S
        while time.monotonic() < end:
            sims = [float(x) for x in re.findall(r"sim\s+([0-9.]+)/", self.stderr)]
            if sims and sims[-1] >= min_sim_s:
                return sims[-1]
            assert self.proc.poll() is None, self.stderr
            time.sleep(0.1)
        pytest.fail(f"the run did not get going within {START_S:.0f} s:\n{self.stderr}")

    def wait(self, timeout: float) -> int:
        try:
            return self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            pytest.fail(f"the orchestrator did not exit within {timeout:.0f} s:\n{self.stderr}")

    def domain(self) -> int:
        m = re.search(r"ROS domain (\d+)", self.stderr)
        assert m, self.stderr
        return int(m.group(1))

    def assert_nothing_left(self) -> None:
        """No process of the run is alive (give the kernel a moment to reap)."""
        end = time.monotonic() + 10.0
        while self.processes() and time.monotonic() < end:
            time.sleep(0.1)
        assert not self.processes(), f"processes left behind: {self.processes()}"

    def cleanup(self) -> None:
        """Whatever failed: no process of this run survives the test."""
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
        for pid in self.processes():
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        self._err.close()
        self._out.close()


@pytest.fixture
def runs(tmp_path):
    """Factory of :class:`Run`; every run is cleaned up after the test."""
    started: list[Run] = []

    def start(*args: str, **kw) -> Run:
        r = Run(tmp_path, *args, **kw)
        started.append(r)
        return r

    yield start
    for r in started:
        r.cleanup()


# ------------------------------------------------------------------ bag checks
def imu_stamps(bag: Bag) -> np.ndarray:
    return np.array([t for _topic, t, _m in bag.messages([T.IMU_RAW], raw=True)],
                    dtype=np.int64)


def assert_no_hole(stamps: np.ndarray) -> None:
    """The IMU stamps are exactly t_1 .. t_n: nothing lost, nothing twice."""
    assert len(stamps) > 0
    np.testing.assert_array_equal(stamps, sample_times_ns(RATE_HZ, 1, len(stamps) + 1))


def payloads(bag_dir: Path, topic: str) -> list[tuple[int, bytes]]:
    with Bag(bag_dir) as bag:
        return [(t, bytes(d)) for _tp, t, d in bag.messages([topic], raw=True)]


# ------------------------------------------------------------------ kill -9 of a node
KILL_CASES = [
    pytest.param("ins", "emulated_ins", id="ins"),
    pytest.param("turntable", "turntable_node", id="turntable", marks=pytest.mark.slow),
    pytest.param("imu", "imu_sim_node", id="imu", marks=pytest.mark.slow),
    pytest.param("recorder", "recorder", id="recorder", marks=pytest.mark.slow),
]


@pytest.mark.parametrize("role,executable", KILL_CASES)
def test_kill_9_of_a_node(runs, role, executable):
    run = runs()
    run.wait_mid_run(2.0)
    os.kill(run.pid_of(executable), signal.SIGKILL)
    code = run.wait(EXIT_AFTER_FAULT_S)
    err = run.stderr
    assert code == 1, err
    assert "Traceback" not in err, err
    m = re.search(rf"rins: error: node '{role}' \({executable}\) stopped unexpectedly "
                  r"\(killed by SIGKILL\) at simulated t = ([0-9.]+) s", err)
    assert m, err
    t_crash = float(m.group(1))
    run.assert_nothing_left()
    # the bag is readable, every message of it (rins_tools.bag checks the counts)
    with Bag(run.bag) as bag:
        stamps = imu_stamps(bag)
        n_error = sum(1 for _ in bag.messages([T.INS_ERROR]))
        n_fix = bag.count(T.INS_FIX)
    assert_no_hole(stamps)
    assert n_error > 0 and n_fix > 0
    if role == "recorder":
        # the recorder's unflushed tail is lost with it; what was written is recovered
        assert "recovered" in err, err
    else:
        # the recorder kept recording to the crash: the clock runs at most the flow
        # window (0.2 s) ahead of the consumers, and stops when one of them dies
        assert stamps[-1] / NS >= t_crash - 1.0, (stamps[-1] / NS, t_crash)
        assert stamps[-1] / NS <= t_crash + 1.0, (stamps[-1] / NS, t_crash)
    summary = json.loads((run.bag / "summary.json").read_text()) \
        if (run.bag / "summary.json").exists() else None
    if summary is not None:
        assert summary["complete"] is False


# ------------------------------------------------------------------ SIGINT, SIGTERM
SIGNAL_CASES = [
    pytest.param(signal.SIGINT, id="SIGINT"),
    pytest.param(signal.SIGTERM, id="SIGTERM", marks=pytest.mark.slow),
]


@pytest.mark.parametrize("sig", SIGNAL_CASES)
def test_signal_to_the_orchestrator_stops_cleanly(runs, sig):
    run = runs()
    run.wait_mid_run(2.0)
    run.proc.send_signal(sig)
    code = run.wait(EXIT_AFTER_FAULT_S)
    err = run.stderr
    assert code == 128 + sig, err
    assert "Traceback" not in err, err
    m = re.search(rf"interrupted by {sig.name} at simulated t = ([0-9.]+) s; bag closed", err)
    assert m, err
    t_stop = float(m.group(1))
    run.assert_nothing_left()
    # finalised: rosbag2 metadata, the summary, every message readable
    assert (run.bag / "metadata.yaml").is_file()
    summary = json.loads((run.bag / "summary.json").read_text())
    assert summary["complete"] is False
    assert summary["lost_samples"] == 0, summary   # the consumers took what was released
    with Bag(run.bag) as bag:
        stamps = imu_stamps(bag)
        errors = [m for _t, _ns, m in bag.messages([T.INS_ERROR])]
    assert_no_hole(stamps)
    assert abs(stamps[-1] / NS - t_stop) <= 1.0 / RATE_HZ + 1e-9, (stamps[-1], t_stop)
    assert summary["samples"]["imu"] == len(stamps)
    # the INS consumed every sample the clock released
    assert errors and errors[-1].imu_samples <= len(stamps)
    assert all(e.status == 0 for e in errors), [e.status for e in errors]


# ------------------------------------------------------------------ two runs at once
@pytest.mark.slow
def test_two_runs_at_once(runs, tmp_path):
    """Different private domains; each bag has exactly its own samples; each run gives
    the numbers ``./rins batch`` gives for its scenario."""
    sets = {"a": "imu.gyro.bias_deg_h=[0.01,0,0]", "b": "imu.gyro.misalignment_arcsec={xz: 5}"}
    a = runs("--set", sets["a"], duration="30s", speed="max", name="a")
    b = runs("--set", sets["b"], duration="30s", speed="max", name="b")
    for r in (a, b):
        assert r.wait(START_S) == 0, r.stderr
    assert a.domain() != b.domain()
    for r in (a, b):
        r.assert_nothing_left()
    n = int(30 * RATE_HZ)
    for name, r in (("a", a), ("b", b)):
        with Bag(r.bag) as bag:
            stamps = imu_stamps(bag)
            errors = [m for _t, _ns, m in bag.messages([T.INS_ERROR])]
        assert_no_hole(stamps)
        assert len(stamps) == n      # cross-talk would bring the other run's samples
        assert all(e.status == 0 for e in errors)
        js = tmp_path / f"{name}-batch.json"
        proc = subprocess.run([*CLI, "batch", "--duration", "30s", "--set",
                               f"imu.rate_hz={RATE_HZ:g}", "--set", sets[name], "--json",
                               str(js)], capture_output=True, text=True, timeout=120)
        assert proc.returncode == 0, proc.stderr
        ref = json.loads(js.read_text())
        # graph = batch to float rounding (contract); errors of mm..m: 1e-9 relative
        assert_allclose([errors[-1].lat_error_m, errors[-1].lon_error_m],
                        [ref["lat_error_m"]["final"], ref["lon_error_m"]["final"]],
                        rtol=1e-9, atol=1e-9)
    # and the two runs did differ (each INS saw its own IMU)
    with Bag(a.bag) as ba, Bag(b.bag) as bb:
        ea = [m.lat_error_m for _t, _ns, m in ba.messages([T.INS_ERROR])]
        eb = [m.lat_error_m for _t, _ns, m in bb.messages([T.INS_ERROR])]
    assert ea != eb


# ------------------------------------------------------------------ determinism
@pytest.mark.slow
def test_same_scenario_and_seed_give_identical_ins_payloads(runs):
    """navgrade (every error term and noise on), the same seed twice: the INS outputs
    are bit-identical, message by message."""
    args = ("--scenario", "navgrade", "--set", "imu.seed=7", "--set", "ins.alignment=truth")
    r1 = runs(*args, duration="20s", speed="max", name="one")
    assert r1.wait(START_S) == 0, r1.stderr
    r2 = runs(*args, duration="20s", speed="max", name="two")
    assert r2.wait(START_S) == 0, r2.stderr
    for topic in (T.INS_ERROR, T.INS_FIX, T.IMU_RAW):
        p1, p2 = payloads(r1.bag, topic), payloads(r2.bag, topic)
        assert len(p1) == len(p2) > 0, topic
        diff = [i for i, (x, y) in enumerate(zip(p1, p2)) if x != y]
        assert not diff, f"{topic}: {len(diff)} messages differ, first at {p1[diff[0]][0]} ns"
    # a different seed does change them (the comparison can fail)
    r3 = runs("--scenario", "navgrade", "--set", "imu.seed=8", "--set", "ins.alignment=truth",
              duration="20s", speed="max",
              name="three")
    assert r3.wait(START_S) == 0, r3.stderr
    assert payloads(r3.bag, T.INS_ERROR) != payloads(r1.bag, T.INS_ERROR)


# ------------------------------------------------------------------ kill -9 of the orchestrator
@pytest.mark.slow
def test_kill_9_of_the_orchestrator_leaves_no_orphan(runs):
    """The orchestrator cannot clean up after SIGKILL: its children go by themselves
    (PR_SET_PDEATHSIG), and the bag is readable, after ``rins_tools.bag.recover`` when
    the recorder had no time to close it."""
    from rins_tools.bag import recover

    run = runs()
    run.wait_mid_run(2.0)
    assert len(run.processes()) >= 5          # orchestrator, 3 nodes, recorder
    os.kill(run.proc.pid, signal.SIGKILL)
    assert run.wait(EXIT_AFTER_FAULT_S) == -signal.SIGKILL
    run.assert_nothing_left()
    if not (run.bag / "metadata.yaml").exists():
        recover(run.bag)
    with Bag(run.bag) as bag:
        assert_no_hole(imu_stamps(bag))
