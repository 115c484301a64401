"""What keeps an MCAP bag readable when its disk fills up: chunk compression, a space
reserve, and chunks written as transactions (ROS-free; used by :class:`rins_tools.bag.BagWriter`).

A bag is a sequence of MCAP chunks followed by a summary (schemas, channels, chunk
index, statistics, footer) and ``metadata.yaml``. rosbags' MCAP writer builds each chunk
in memory and writes it when it passes 1 MiB (and :meth:`BagWriter.flush` writes the
pending one every second). If the disk fills up, or any other write fails, half a chunk
may be on disk and nothing of the summary. Here:

* every chunk write is a transaction: the file offset before it is remembered, the chunk
  is written unbuffered (:class:`WholeWrites`: all of it reaches the OS, or an error);
  on an ``OSError`` the file is truncated back to
  that offset, the chunk's messages are taken off the counts, and :class:`BagWriteError`
  says what happened and how far the bag got;
* a reserve file (:data:`RESERVE_BYTES`) is written next to the bag when it opens. After
  a failed write it is deleted, which gives back the room for the summary and
  ``metadata.yaml`` (and the logs of a run): the bag is closed normally, complete up to
  its last whole chunk, and every reader opens it.

Chunk compression (``zstd``, ``lz4`` or ``none``) is MCAP's own, so every MCAP reader
(rosbags, the ``mcap`` package, Foxglove, ``ros2 bag``) decompresses it; the rosbag2
metadata then says ``compression_mode: ''`` as rosbag2's own MCAP presets write (the
compression is inside the storage, not of whole files or messages).
"""
from __future__ import annotations

import errno
import io
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

#: Chunk compressions a bag may use, and the default.
COMPRESSIONS: tuple[str, ...] = ("zstd", "lz4", "none")
DEFAULT_COMPRESSION = "zstd"
#: zstd level: 1 is zstd's fast end with most of its ratio (rosbag2's ``zstd_fast``
#: preset also favours speed over size); a recorder must keep up with the graph.
ZSTD_LEVEL = 1
#: Room kept free for closing a bag after a failed write: the chunk index (about 100
#: bytes a chunk: 9 GB of 1 MiB chunks is under 1 MB), statistics, metadata.yaml, logs.
RESERVE_BYTES = 4 << 20
#: File name of the reserve inside the bag directory (removed when the bag closes).
RESERVE_NAME = ".rins-reserve"


#: Bag bytes per IMU sample with the default topics (IMU, gimbal state and joints, /clock,
#: /tf at 10 Hz) and per output (the INS's four topics, truth, temperature, diagnostics),
#: measured on navgrade at 100 Hz (bench/bench_graph.py prints the measured figure; the
#: constants are rounded up about 10 %).
BYTES_PER_SAMPLE: dict[str, float] = {"none": 850.0, "zstd": 120.0, "lz4": 150.0}
BYTES_PER_OUTPUT: dict[str, float] = {"none": 3000.0, "zstd": 600.0, "lz4": 800.0}
#: Print the estimate before a run whose bag is larger than this.
ANNOUNCE_BYTES = 100e6


def estimate_bytes(n_imu: int, n_outputs: int, compression: str) -> float:
    """Estimated size of a run's bag [bytes]: ``n_imu`` IMU samples, ``n_outputs`` INS
    outputs, plus the reserve and the summary."""
    return (n_imu * BYTES_PER_SAMPLE[compression] + n_outputs * BYTES_PER_OUTPUT[compression]
            + RESERVE_BYTES + (1 << 20))


def human_bytes(n: float) -> str:
    """``1.2 GB``-style size (decimal units)."""
    for unit, k in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= k:
            return f"{n / k:.1f} {unit}"
    return f"{n:.0f} B"


def check_space(bag: Path, n_imu: int, n_outputs: int, compression: str) -> float:
    """Before recording: the estimated size of ``bag``; printed when large, and a UserError
    (exit 2) when the free space where it goes is clearly too small (below the estimate).

    Returns
    -------
    float
        The estimate [bytes].
    """
    import shutil
    import sys

    from rins_common.errors import UserError

    need = estimate_bytes(n_imu, n_outputs, compression)
    where = next((p for p in (bag, *bag.parents) if p.exists()), Path("."))
    free = shutil.disk_usage(where).free
    if free < need:
        raise UserError(f"--bag {str(bag)!r}: not enough free space: the bag needs about "
                        f"{human_bytes(need)} ({n_imu} IMU samples, {compression}) and "
                        f"{human_bytes(free)} are free on {where}; allowed: a run that fits "
                        "(--duration, imu.rate_hz), another --bag, or --no-record")
    if need > ANNOUNCE_BYTES:
        print(f"rins: the bag will take about {human_bytes(need)} ({compression}); "
              f"{human_bytes(free)} free on {where}", file=sys.stderr, flush=True)
    return need


class BagWriteError(OSError):
    """Writing a bag failed (the disk is full, or any other ``OSError``).

    Attributes
    ----------
    bag : Path
        The bag directory.
    reason : str
        The OS's words in lower case (``no space left on device``).
    errno : int
        The error number (an ``OSError``: the CLI reports any as exit 1).
    """

    def __init__(self, bag: Path, exc: OSError) -> None:
        self.bag = Path(bag)
        self.reason = (exc.strerror or str(exc)).lower()
        super().__init__(exc.errno or errno.EIO, self.reason)

    def __str__(self) -> str:
        return f"writing {self.bag}: {self.reason}"


def check_compression(name: str) -> str:
    """``name`` when it is one of :data:`COMPRESSIONS`, else a UserError naming it."""
    if name not in COMPRESSIONS:
        from rins_common.errors import UserError

        raise UserError(f"--compression: {name!r} is not allowed; allowed: "
                        + ", ".join(COMPRESSIONS))
    return name


def compressor(name: str) -> tuple[str, Callable[[bytes], bytes]]:
    """``(mcap compression name, function)`` for a chunk compression of :data:`COMPRESSIONS`."""
    if name == "zstd":
        import zstandard

        ctx = zstandard.ZstdCompressor(level=ZSTD_LEVEL)
        return "zstd", ctx.compress
    if name == "lz4":
        import lz4.frame

        return "lz4", lz4.frame.compress
    if name == "none":
        return "", bytes
    raise ValueError(f"compression {name!r}: allowed {', '.join(COMPRESSIONS)}")


@dataclass(frozen=True)
class WrittenChunk:
    """A chunk on disk: where it starts, its messages per channel, its newest stamp."""

    start: int
    counts: dict[int, int]
    end_ns: int


@dataclass
class Durability:
    """Bookkeeping of the chunk transactions of one bag (see the module docstring)."""

    bag: Path
    chunks: list[WrittenChunk] = field(default_factory=list)
    failed: BagWriteError | None = None

    @property
    def last_good_end_ns(self) -> int:
        """Newest message stamp in a chunk on disk (-1: none)."""
        return max((c.end_ns for c in self.chunks), default=-1)


def make_reserve(bag: Path) -> None:
    """Write the reserve file: real blocks (not a sparse file), so they are there to free."""
    with open(bag / RESERVE_NAME, "wb") as f:
        f.write(b"\0" * RESERVE_BYTES)
        f.flush()
        os.fsync(f.fileno())


def drop_reserve(bag: Path) -> None:
    """Delete the reserve (idempotent)."""
    try:
        (bag / RESERVE_NAME).unlink()
    except FileNotFoundError:
        pass


class WholeWrites(io.FileIO):
    """An unbuffered file whose ``write`` writes everything or raises.

    A buffered file keeps the bytes the OS refused and tries them again at every later
    seek, flush and close, so a failed write could never be undone; a raw ``FileIO`` may
    write part of a record near a size limit and say so only in its return value. The
    bag file is written a chunk at a time (the messages are collected in memory), so
    unbuffered costs nothing.
    """

    def write(self, data: Any) -> int:
        view = memoryview(data).cast("B")
        done = 0
        while done < len(view):
            n = super().write(view[done:])
            if not n:
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
            done += n
        return done


def install(writer: Any, bag: Path, compression: str) -> Durability:
    """Give an open rosbags MCAP ``writer`` its chunk compression and transactional chunk
    writes; returns the bookkeeping the caller asks after a failure."""
    storage = writer.storage
    storage.compression, storage.compressor = compressor(compression)
    storage.bio.flush()                        # the magic and header record, so far
    storage.bio.close()
    storage.bio = WholeWrites(storage.path, "r+b")
    storage.bio.seek(0, io.SEEK_END)
    state = Durability(bag)
    original = storage.close_chunk

    def close_chunk() -> None:
        if state.failed is not None:
            raise state.failed
        start = storage.bio.tell()
        n_chunks = len(storage.chunks)
        pending = storage.chunk
        try:
            original()
        except OSError as exc:
            state.failed = BagWriteError(bag, exc)
            _roll_back(writer, storage, start, n_chunks, pending)
            raise state.failed from None
        state.chunks.append(WrittenChunk(start, {c: len(m) for c, m in pending.msgs.items()},
                                         pending.message_end_time))

    storage.close_chunk = close_chunk
    return state


def _roll_back(writer: Any, storage: Any, start: int, n_chunks: int, pending: Any) -> None:
    """Undo a chunk that did not reach the disk whole: truncate the file, forget its index
    entry and take its messages off both writers' counts."""
    storage.bio.truncate(start)                # unbuffered: nothing is left to retry
    storage.bio.seek(start)
    del storage.chunks[n_chunks:]
    for cid, msgs in pending.msgs.items():
        storage.channel_stats[cid] -= len(msgs)
    # the storage's counts are now exact; the writer's may lack the message whose write
    # closed the chunk (rosbags counts it after the storage returns)
    for cid in writer.counts:
        writer.counts[cid] = storage.channel_stats.get(cid, 0)
    storage.chunk = type(pending)(2**63 - 1, 0, type(pending.bio)(), type(pending.msgs)(list))


def finish_after_failure(writer: Any, state: Durability) -> None:
    """Close a bag whose last write failed: free the reserve, then write the summary and
    metadata.yaml of the chunks on disk. When even that does not fit (a file-size limit
    leaves no room after the last chunk), drop chunks from the end until it does."""
    drop_reserve(state.bag)
    storage = writer.storage
    while True:
        end = state.last_good_end_ns
        if end >= 0:
            storage.message_end_time = min(storage.message_end_time, end)
            writer.max_timestamp = min(writer.max_timestamp, end)
        try:
            writer.close()
            return
        except OSError:
            if not state.chunks:
                raise
        last = state.chunks.pop()
        storage.bio.truncate(last.start)
        storage.bio.seek(last.start)
        del storage.chunks[len(state.chunks):]
        for cid, n in last.counts.items():
            storage.channel_stats[cid] -= n
            writer.counts[cid] = storage.channel_stats[cid]


__all__ = ["COMPRESSIONS", "DEFAULT_COMPRESSION", "check_compression", "estimate_bytes",
           "check_space", "human_bytes", "BYTES_PER_SAMPLE", "BYTES_PER_OUTPUT", "ZSTD_LEVEL",
           "RESERVE_BYTES", "RESERVE_NAME",
           "BagWriteError", "compressor", "Durability", "WrittenChunk", "WholeWrites", "make_reserve", "drop_reserve",
           "install", "finish_after_failure"]
