"""A full disk while recording: detected at once, one line naming the bag, the error and
how far it got, exit 1, the bag readable up to there, no process left, no traceback.

The disk is a small tmpfs the test mounts (root in a container that allows it); where
mounting is not allowed, the same failure is injected with a file-size limit
(``ulimit -f``, inherited by every process of the run: the write fails with EFBIG).
"""
from __future__ import annotations

import errno
import os
import re
import shutil
import subprocess
import time
from pathlib import Path

import pytest

from rins_tools import bag as B
from rins_tools.bag_storage import BagWriteError

ROOT = Path(__file__).resolve().parents[1]
MB = 1 << 20


def _mount_tmpfs(path: Path, size_mb: int) -> bool:
    path.mkdir(parents=True, exist_ok=True)
    if os.geteuid() != 0 or shutil.which("mount") is None:
        return False
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size_mb}m", "tmpfs", str(path)],
                          capture_output=True, text=True)
    return proc.returncode == 0


@pytest.fixture
def small_disk(tmp_path):
    """``(directory, mounted)``: a 40 MB tmpfs, or a plain directory when mounting is not
    allowed (then the tests inject the failure with a file-size limit)."""
    d = tmp_path / "disk"
    mounted = _mount_tmpfs(d, 40)
    try:
        yield d, mounted
    finally:
        if mounted:
            subprocess.run(["umount", "-l", str(d)], capture_output=True)


def _fill(disk: Path, leave_bytes: int) -> None:
    """Fill ``disk`` to ``leave_bytes`` free. A run writing at full speed may get there
    first (a loaded machine): a disk already full is the state wanted, not an error."""
    free = shutil.disk_usage(disk).free
    try:
        with open(disk / "filler", "wb") as f:
            f.truncate(0)
            chunk = b"\0" * MB
            for _ in range(max(0, (free - leave_bytes) // MB)):
                f.write(chunk)
    except OSError as exc:
        if exc.errno != errno.ENOSPC:
            raise


def test_writer_stops_cleanly_and_the_bag_reads_back(small_disk):
    disk, mounted = small_disk
    if not mounted:
        pytest.skip("needs a small filesystem (mount not allowed here; the e2e test injects)")
    path = disk / "bag"
    w = B.BagWriter(path)
    _fill(disk, 2 * MB)                       # 2 MB left besides the 4 MB reserve
    payload = os.urandom(300)                 # incompressible, so the disk fills
    with pytest.raises(BagWriteError) as err:
        for k in range(10**6):
            w.write_raw("/rins/imu/data_raw", k * 10_000_000, b"\0\1\0\0" + payload)
    assert "no space left on device" in str(err.value) and str(path) in str(err.value)
    recorded = w.recorded()["/rins/imu/data_raw"]
    w.close()
    assert not (path / ".rins-reserve").exists()
    with B.Bag(path) as bag:
        assert bag.count("/rins/imu/data_raw") == recorded > 1000
        stamps = [t for _topic, t, _m in bag.messages(["/rins/imu/data_raw"], raw=True)]
    assert stamps == [k * 10_000_000 for k in range(recorded)]   # no hole, nothing extra
    from mcap.reader import make_reader
    with open(next(path.glob("*.mcap")), "rb") as f:
        assert sum(1 for _ in make_reader(f).iter_messages()) == recorded


def _rins_processes(marker: str) -> list[str]:
    out = subprocess.run(["pgrep", "-af", marker], capture_output=True, text=True).stdout
    return [line for line in out.splitlines() if "pgrep" not in line]


def test_run_on_a_full_disk_is_one_line_exit_1_and_a_readable_bag(small_disk):
    disk, mounted = small_disk
    bag = disk / "full-disk-bag"
    cmd = [str(ROOT / "rins"), "run", "--scenario", "navgrade", "--duration", "1800s",
           "--bag", str(bag)]
    if not mounted:          # inject: every file of the run <= 12 MB (the reserve is 4 MB)
        cmd = ["bash", "-c", "ulimit -f 12288 && exec " + " ".join(cmd)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if mounted:               # fill the disk once the bag has its reserve and its first chunks
        deadline = time.monotonic() + 120
        while not (bag / ".rins-reserve").exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        # samples on disk before the fill (a chunk goes out every second): else the run may
        # still be starting its nodes when the disk fills, and nothing is recorded
        while sum(f.stat().st_size for f in bag.glob("*.mcap")) < 32 * 1024 \
                and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.05)
        _fill(disk, 1 * MB)
    out, err = proc.communicate(timeout=600)
    assert proc.returncode == 1, err
    assert "Traceback" not in err
    reason = "no space left on device" if mounted else "file too large"
    line = re.search(rf"^rins: error: writing {re.escape(str(bag))}: {reason} at t=(\d+\.\d) s "
                     r"\((\d+) of 180000 IMU samples recorded\)$", err, re.M)
    assert line, err
    t_s, n = float(line[1]), int(line[2])
    assert 0 < n < 180000 and 0 < t_s < 1800
    with B.Bag(bag) as b:
        assert b.count("/rins/imu/data_raw") == n
    assert abs(t_s - n / 100.0) < 2.0       # the stamp reached and the count agree (100 Hz)
    time.sleep(0.5)
    assert _rins_processes(str(bag)) == []


def test_a_run_that_cannot_fit_is_refused_up_front(tmp_path, small_disk):
    disk, mounted = small_disk
    if not mounted:
        pytest.skip("needs a small filesystem")
    proc = subprocess.run([str(ROOT / "rins"), "run", "--scenario", "navgrade", "--duration",
                           "2d", "--bag", str(disk / "too-big")], capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    assert re.search(r"not enough free space: the bag needs about [0-9.]+ GB \(17280000 IMU "
                     r"samples, zstd\) and [0-9.]+ MB are free", proc.stderr), proc.stderr
    assert not (disk / "too-big").exists()
