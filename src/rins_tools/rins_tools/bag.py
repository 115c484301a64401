"""MCAP rosbag2 bags of rins: the one place that writes and reads them (ROS-free).

Built on ``rosbags`` 0.11 (``Writer(path, version=9, storage_plugin=MCAP)``), so it works
without rclpy: the recorder writes the serialized CDR bytes it receives, the batch engine
serializes its own messages with :meth:`BagWriter.write_msg`, and ``./rins report`` and
``./rins replay`` read bags back with :class:`Bag`.

Every connection carries its message definition (the ``.msg`` text of ``rins_msgs``
registered in a Jazzy typestore) and the QoS its publisher offers, so a bag opens in
Foxglove and any MCAP ROS 2 reader. Bag timestamps are the messages' own stamps in
simulated time (``header.stamp``, or ``clock`` for ``/clock``), not receive times.

Layout of a bag written by ``./rins run``::

    <DIR>/metadata.yaml        rosbag2 metadata (version 9): topics, counts, QoS
    <DIR>/<DIR name>.mcap      the messages (chunked, indexed at the end)
    <DIR>/logs/<node>.log      stdout/stderr of every process of the run
    <DIR>/summary.json         the summary (the contract's JSON)
    <DIR>/report/*.png         the report plots
"""
from __future__ import annotations

import math
import struct
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from functools import cache, lru_cache
from pathlib import Path
from typing import Any

from rins_common import topics as T
from rins_common.errors import UserError

from . import bag_storage as S
from .bag_storage import BagWriteError

#: rosbag2 metadata version written (the newest rosbags writes; Jazzy reads it).
BAG_VERSION = 9


# ---------------------------------------------------------------------------- QoS
@dataclass(frozen=True)
class QosSpec:
    """A QoS profile (RELIABLE, KEEP_LAST ``depth``, ``durability``).

    One description turned into an ``rclpy`` profile (:meth:`to_rclpy`) for the
    recorder and player and into a ``rosbags`` profile (:meth:`to_rosbags`) for the
    bag's ``offered_qos_profiles``, so what the bag says is what was used.
    """

    depth: int
    durability: str = "volatile"  # or "transient_local" (latched)
    reliability: str = "reliable"

    def to_rclpy(self) -> Any:
        """The matching ``rclpy.qos.QoSProfile`` (imports rclpy)."""
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

        return QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=self.depth,
            reliability=(ReliabilityPolicy.RELIABLE if self.reliability == "reliable"
                         else ReliabilityPolicy.BEST_EFFORT),
            durability=(DurabilityPolicy.TRANSIENT_LOCAL if self.durability == "transient_local"
                        else DurabilityPolicy.VOLATILE))

    def to_rosbags(self) -> Any:
        """The matching ``rosbags.interfaces.Qos`` (as stored in metadata.yaml)."""
        from rosbags.interfaces import (
            Qos,
            QosDurability,
            QosHistory,
            QosLiveliness,
            QosReliability,
            QosTime,
        )

        zero = QosTime(0, 0)  # 0 = rmw's "unspecified/infinite" for these durations
        return Qos(
            history=QosHistory.KEEP_LAST, depth=self.depth,
            reliability=(QosReliability.RELIABLE if self.reliability == "reliable"
                         else QosReliability.BEST_EFFORT),
            durability=(QosDurability.TRANSIENT_LOCAL if self.durability == "transient_local"
                        else QosDurability.VOLATILE),
            deadline=zero, lifespan=zero,
            liveliness=QosLiveliness.AUTOMATIC, liveliness_lease_duration=zero,
            avoid_ros_namespace_conventions=False)


#: Sample and output topics: reliable, deeper than the flow window (nothing is dropped).
SAMPLE_QOS = QosSpec(T.SAMPLE_QUEUE_DEPTH)
#: Latched topics (/rins/scenario, /rins/imu/error_model).
LATCHED_QOS = QosSpec(1, "transient_local")
#: /clock.
CLOCK_QOS = QosSpec(T.CLOCK_QUEUE_DEPTH)
#: /rins/flow/ack.
ACK_QOS = QosSpec(T.ACK_QUEUE_DEPTH)
#: /diagnostics (diagnostic_updater publishes reliable, volatile).
DIAGNOSTICS_QOS = QosSpec(100)


@dataclass(frozen=True)
class TopicSpec:
    """A topic of the rins graph: name, ROS 2 type (``pkg/msg/Name``) and QoS."""

    name: str
    msgtype: str
    qos: QosSpec


#: Every topic of the rins graph, in the order the recorder subscribes to them.
TOPICS: dict[str, TopicSpec] = {s.name: s for s in (
    TopicSpec(T.CLOCK, "rosgraph_msgs/msg/Clock", CLOCK_QOS),
    TopicSpec(T.SCENARIO, "std_msgs/msg/String", LATCHED_QOS),
    TopicSpec(T.IMU_ERROR_MODEL, "rins_msgs/msg/ImuErrorModel", LATCHED_QOS),
    TopicSpec(T.GIMBAL_STATE, "rins_msgs/msg/GimbalState", SAMPLE_QOS),
    TopicSpec(T.GIMBAL_JOINTS, "sensor_msgs/msg/JointState", SAMPLE_QOS),
    TopicSpec(T.IMU_RAW, "sensor_msgs/msg/Imu", SAMPLE_QOS),
    TopicSpec(T.IMU_TEMPERATURE, "sensor_msgs/msg/Temperature", SAMPLE_QOS),
    TopicSpec(T.HEIGHT_REFERENCE, "geometry_msgs/msg/PointStamped", SAMPLE_QOS),
    TopicSpec(T.TRUTH_FIX, "sensor_msgs/msg/NavSatFix", SAMPLE_QOS),
    TopicSpec(T.TRUTH_ODOM, "nav_msgs/msg/Odometry", SAMPLE_QOS),
    TopicSpec(T.INS_FIX, "sensor_msgs/msg/NavSatFix", SAMPLE_QOS),
    TopicSpec(T.INS_ODOM, "nav_msgs/msg/Odometry", SAMPLE_QOS),
    TopicSpec(T.INS_IMU, "sensor_msgs/msg/Imu", SAMPLE_QOS),
    TopicSpec(T.INS_ERROR, "rins_msgs/msg/NavError", SAMPLE_QOS),
    TopicSpec(T.INS_ALIGNMENT, "rins_msgs/msg/Alignment", LATCHED_QOS),
    TopicSpec(T.DIAGNOSTICS, "diagnostic_msgs/msg/DiagnosticArray", DIAGNOSTICS_QOS),
    TopicSpec(T.TF, "tf2_msgs/msg/TFMessage", SAMPLE_QOS),
    TopicSpec(T.TF_STATIC, "tf2_msgs/msg/TFMessage", LATCHED_QOS),
    TopicSpec(T.ROBOT_DESCRIPTION, "std_msgs/msg/String", LATCHED_QOS),
    TopicSpec(T.FLOW_ACK, "rins_msgs/msg/FlowAck", ACK_QOS),
)}

#: Topics a recorder does not take from the wire: flow-control traffic (wall-clock
#: stamped, not data) and /rins/scenario, which the recorder writes from the resolved
#: scenario it is given.
NOT_RECORDED: frozenset[str] = frozenset({T.FLOW_ACK, T.SCENARIO})


# ---------------------------------------------------------------------------- types
def msg_dir() -> Path:
    """Directory of the ``rins_msgs`` ``.msg`` files: the installed share directory
    when ``rins_msgs`` is built (ament index), else the source tree."""
    try:
        from ament_index_python.packages import get_package_share_directory

        installed = Path(get_package_share_directory("rins_msgs")) / "msg"
        if any(installed.glob("*.msg")):
            return installed
    except Exception:
        pass
    source = Path(__file__).resolve().parents[2] / "rins_msgs" / "msg"
    if any(source.glob("*.msg")):
        return source
    raise RuntimeError("cannot find the rins_msgs message definitions (neither installed "
                       f"nor in the source tree at {source})")


@lru_cache(maxsize=1)
def typestore() -> Any:
    """A ROS 2 Jazzy ``rosbags`` typestore with every ``rins_msgs`` type registered."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    types: dict[str, Any] = {}
    for path in sorted(msg_dir().glob("*.msg")):
        types.update(get_types_from_msg(path.read_text(), f"rins_msgs/msg/{path.stem}"))
    store.register(types)
    return store


def _first_field_is_stamp(msgtype: str) -> bool:
    """True when the CDR form of ``msgtype`` starts with a Time (``header.stamp`` or
    ``clock``): its stamp can be read from the bytes without deserializing."""
    store = typestore()
    fields = store.fielddefs[msgtype][1]
    if not fields:
        return False
    _name, (_kind, ref) = fields[0]
    return ref in ("std_msgs/msg/Header", "builtin_interfaces/msg/Time")


@cache
def has_stamp(msgtype: str) -> bool:
    """Whether :func:`cdr_stamp_ns` applies to messages of ``msgtype``."""
    try:
        return _first_field_is_stamp(msgtype)
    except KeyError:
        return False


_LE = struct.Struct("<iI")
_BE = struct.Struct(">iI")


def cdr_stamp_ns(data: bytes | memoryview) -> int:
    """Stamp [ns] of a CDR-serialized message whose first field is a Time
    (``std_msgs/Header`` or ``builtin_interfaces/Time``): sec (int32) and nanosec
    (uint32) right after the 4-byte encapsulation header."""
    fmt = _LE if data[1] == 1 else _BE  # CDR_LE = 0x0001, CDR_BE = 0x0000
    sec, nsec = fmt.unpack_from(data, 4)
    return sec * 1_000_000_000 + nsec


def tf_stamp_ns(data: bytes | memoryview) -> int | None:
    """Stamp [ns] of the first transform of a CDR ``tf2_msgs/TFMessage`` (the sequence
    length, uint32, then the first ``TransformStamped``'s header), None when it is empty."""
    fmt = _LE if data[1] == 1 else _BE
    (n,) = (struct.unpack_from("<I" if data[1] == 1 else ">I", data, 4))
    if n == 0:
        return None
    sec, nsec = fmt.unpack_from(data, 8)
    return sec * 1_000_000_000 + nsec


def deserialize(data: bytes | memoryview, msgtype: str) -> Any:
    """Decode CDR bytes into a rosbags message object (attribute access like ROS)."""
    return typestore().deserialize_cdr(bytes(data), msgtype)


def serialize(msg: Any, msgtype: str) -> bytes:
    """Encode a rosbags message object as CDR bytes."""
    return bytes(typestore().serialize_cdr(msg, msgtype))


def message_class(msgtype: str) -> Any:
    """The rosbags dataclass of ``msgtype`` (e.g. to build NavError records)."""
    return typestore().types[msgtype]


# ---------------------------------------------------------------------------- writer
class BagWriter:
    """Write an MCAP rosbag2 bag (version 9), chunk-compressed, that survives a full disk.

    Parameters
    ----------
    path : str or Path
        Bag directory; must not exist (a bag is never overwritten).
    compression : {"zstd", "lz4", "none"}
        MCAP chunk compression (:mod:`rins_tools.bag_storage`).

    Raises
    ------
    BagWriteError
        From any write (and :meth:`flush`) once a write failed: the disk is full, or any
        other ``OSError``. :meth:`close` then still closes the bag, complete up to its last
        whole chunk (see :mod:`rins_tools.bag_storage`).

    Examples
    --------
    >>> with BagWriter("out") as w:                                    # doctest: +SKIP
    ...     w.write_raw("/rins/imu/data_raw", t_ns, cdr_bytes)
    """

    def __init__(self, path: str | Path, compression: str = S.DEFAULT_COMPRESSION) -> None:
        from rosbags.rosbag2 import StoragePlugin, Writer

        self.path = Path(path)
        if compression not in S.COMPRESSIONS:
            raise UserError(f"--compression: {compression!r} is not allowed; allowed: "
                            + ", ".join(S.COMPRESSIONS))
        if self.path.exists():
            raise UserError(f"bag directory {str(self.path)!r} already exists; "
                            "choose another --bag DIR (a bag is never overwritten)")
        self.compression = compression
        self._writer = Writer(self.path, version=BAG_VERSION, storage_plugin=StoragePlugin.MCAP)
        self._writer.open()
        self._durability = S.install(self._writer, self.path, compression)
        self._conns: dict[str, Any] = {}
        self.counts: dict[str, int] = {}
        self._closed = False
        try:
            S.make_reserve(self.path)
        except OSError as exc:                 # no room even for the reserve: an empty bag
            self._durability.failed = S.BagWriteError(self.path, exc)
            self._closed = True
            try:
                S.finish_after_failure(self._writer, self._durability)
            except OSError:
                pass
            raise self._durability.failed from None

    @property
    def failed(self) -> S.BagWriteError | None:
        """The write error that stopped this bag, or None."""
        return self._durability.failed

    @property
    def last_good_end_ns(self) -> int:
        """Newest message stamp in a chunk that reached the disk (-1: none yet)."""
        return self._durability.last_good_end_ns

    def add_topic(self, topic: str, msgtype: str | None = None,
                  qos: QosSpec | None = None) -> None:
        """Declare ``topic`` (type and QoS default to :data:`TOPICS`); idempotent."""
        if topic in self._conns:
            return
        spec = TOPICS.get(topic)
        msgtype = msgtype or (spec.msgtype if spec else None)
        if msgtype is None:
            raise ValueError(f"unknown topic {topic}: give its msgtype")
        qos = qos or (spec.qos if spec else SAMPLE_QOS)
        self._conns[topic] = self._writer.add_connection(
            topic, msgtype, typestore=typestore(), offered_qos_profiles=[qos.to_rosbags()])
        self.counts[topic] = 0

    def write_raw(self, topic: str, t_ns: int, data: bytes | memoryview) -> None:
        """Write serialized CDR ``data`` of ``topic`` at bag time ``t_ns``."""
        if self._durability.failed is not None:
            raise self._durability.failed
        conn = self._conns.get(topic)
        if conn is None:
            self.add_topic(topic)
            conn = self._conns[topic]
        self._writer.write(conn, int(t_ns), data)
        self.counts[topic] += 1

    def write_msg(self, topic: str, t_ns: int, msg: Any) -> None:
        """Serialize a rosbags message object and write it (type from :data:`TOPICS`
        or from an earlier :meth:`add_topic`)."""
        if topic not in self._conns:
            self.add_topic(topic)
        self.write_raw(topic, t_ns, serialize(msg, self._conns[topic].msgtype))

    def flush(self) -> None:
        """Close the pending chunk and push it to the file: whatever was written so far
        survives a crash of this process (a bag can be recovered up to here)."""
        storage = self._writer.storage
        if storage is not None and storage.chunk.bio.tell():
            storage.close_chunk()

    def recorded(self) -> dict[str, int]:
        """Messages per topic that are in the bag (on disk, or pending in whole)."""
        return {t: self._writer.counts[c.id] for t, c in self._conns.items()}

    def close(self) -> None:
        """Finish the MCAP file (index, summary) and write ``metadata.yaml``; after a
        failed write, the bag as it was up to its last whole chunk."""
        if self._closed:
            return
        self._closed = True
        if self._durability.failed is None:
            try:
                self.flush()
            except S.BagWriteError:
                pass
        if self._durability.failed is not None:
            self.counts = self.recorded()
            S.finish_after_failure(self._writer, self._durability)
            return
        end = self._writer.storage.bio.tell()
        try:
            self._writer.close()
        except OSError as exc:                 # no room for the summary: use the reserve
            self._durability.failed = S.BagWriteError(self.path, exc)
            self._writer.storage.bio.truncate(end)
            self._writer.storage.bio.seek(end)
            S.finish_after_failure(self._writer, self._durability)
            raise self._durability.failed from None
        S.drop_reserve(self.path)

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# ---------------------------------------------------------------------------- reader
@dataclass(frozen=True)
class TopicInfo:
    """A topic of a bag: ROS 2 type and message count."""

    msgtype: str
    count: int


class Bag:
    """A rins bag opened for reading; every problem is a :class:`UserError` naming
    the bag and what is wrong (missing, not a bag, truncated, corrupted).

    Parameters
    ----------
    path : str or Path
        Bag directory (with ``metadata.yaml``) or the ``.mcap`` file inside it.
    """

    def __init__(self, path: str | Path) -> None:
        from rosbags.rosbag2 import Reader

        p = Path(path)
        if p.is_file() and p.suffix == ".mcap" and (p.parent / "metadata.yaml").exists():
            p = p.parent
        self.path = p
        if not p.exists():
            raise UserError(f"bag {str(p)!r} does not exist")
        if p.is_dir() and not (p / "metadata.yaml").exists():
            if any(p.glob("*.mcap")):
                raise UserError(f"bag {str(p)!r} was not finalised (no metadata.yaml): the "
                                "recording was cut off before the recorder could close it")
            raise UserError(f"{str(p)!r} is not a rosbag2 bag (no metadata.yaml in it)")
        if p.is_file():
            raise UserError(f"{str(p)!r} is not a rosbag2 bag directory")
        try:
            self._reader = Reader(p)
            self._reader.open()
        except Exception as exc:
            raise UserError(f"bag {str(p)!r} cannot be read: it is truncated or corrupted "
                            f"({_reason(exc)})") from None
        self._conns = {c.topic: c for c in self._reader.connections}
        self.topics: dict[str, TopicInfo] = {
            c.topic: TopicInfo(c.msgtype, int(c.msgcount)) for c in self._reader.connections}
        try:
            store = typestore()
            missing_types = [c.msgtype for c in self._reader.connections
                             if c.msgtype not in store.types]
            if missing_types:  # e.g. a bag recorded with another message package: learn them
                from rosbags.typesys import get_types_from_msg
                for c in self._reader.connections:
                    if c.msgtype in missing_types and c.msgdef.data:
                        store.register(get_types_from_msg(c.msgdef.data, c.msgtype))
        except Exception as exc:
            raise UserError(f"bag {str(p)!r}: cannot decode its message definitions "
                            f"({_reason(exc)})") from None

    # -- metadata
    def count(self, topic: str) -> int:
        """Messages of ``topic`` in the bag (0 when absent)."""
        info = self.topics.get(topic)
        return info.count if info else 0

    def require(self, *topics: str, what: str = "") -> None:
        """Raise :class:`UserError` naming every topic of ``topics`` that the bag lacks
        (absent or without messages)."""
        missing = [t for t in topics if self.count(t) == 0]
        if missing:
            raise UserError(f"bag {str(self.path)!r} has no {', '.join(missing)} messages"
                            + (f" ({what})" if what else "")
                            + "; it has: " + (", ".join(f"{t} ({i.count})"
                                                        for t, i in sorted(self.topics.items()))
                                              or "no topics"))

    @property
    def custom_data(self) -> dict[str, str]:
        """``custom_data`` of metadata.yaml (the recorder stores ``rins.*`` entries)."""
        try:
            return dict(self._reader.storage.metadata.custom or {})
        except AttributeError:
            return {}

    @property
    def start_ns(self) -> int:
        return int(self._reader.start_time) if self._reader.message_count else 0

    @property
    def end_ns(self) -> int:
        return int(self._reader.end_time) - 1 if self._reader.message_count else 0

    # -- messages
    def messages(self, topics: Iterable[str] | None = None, raw: bool = False,
                 start_ns: int | None = None) -> Iterator[tuple[str, int, Any]]:
        """Yield ``(topic, t_ns, message)`` in time order, decoded (rosbags objects)
        unless ``raw``, for ``topics`` (default all; absent topics are skipped), from
        ``start_ns`` on. One iteration at a time per bag (the reader has one file
        position)."""
        conns = (list(self._conns.values()) if topics is None
                 else [self._conns[t] for t in topics if t in self._conns])
        if not conns:
            return
        store = typestore()
        read = dict.fromkeys((c.topic for c in conns), 0)
        try:
            for conn, t_ns, data in self._reader.messages(connections=conns, start=start_ns):
                read[conn.topic] += 1
                if raw:
                    yield conn.topic, t_ns, data
                else:
                    yield conn.topic, t_ns, store.deserialize_cdr(data, conn.msgtype)
        except UserError:
            raise
        except Exception as exc:
            raise UserError(f"bag {str(self.path)!r} is corrupted: reading failed "
                            f"({_reason(exc)})") from None
        # A damaged chunk without a checksum can end early without an error (rosbags
        # skips what it cannot parse): the metadata's counts tell. Never lose silently.
        short = [(t, n, self.count(t)) for t, n in read.items()
                 if start_ns is None and n < self.count(t)]
        if short:
            raise UserError(f"bag {str(self.path)!r} is corrupted: only "
                            + ", ".join(f"{n} of {m} {t}" for t, n, m in short)
                            + " messages could be read")

    def sampled(self, topic: str, max_points: int) -> Iterator[tuple[int, Any]]:
        """Every k-th decoded message of ``topic`` (k chosen so at most ``max_points``
        come out, the last one always included): plots of long bags stay cheap because
        only the kept messages are decoded."""
        n = self.count(topic)
        if n == 0:
            return
        every = max(1, math.ceil(n / max(1, max_points)))
        msgtype = self.topics[topic].msgtype
        for i, (_t, t_ns, data) in enumerate(self.messages([topic], raw=True)):
            if i % every == 0 or i == n - 1:
                try:
                    yield t_ns, deserialize(data, msgtype)
                except Exception as exc:
                    raise UserError(f"bag {str(self.path)!r} is corrupted: a {topic} "
                                    f"message does not decode ({_reason(exc)})") from None

    def last_stamp(self, topic: str) -> int | None:
        """Largest stamp [ns] of ``topic`` (reads only the end of the bag when it can)."""
        if not self.count(topic):
            return None
        last = None
        for span in (10 * 1_000_000_000, None):  # the last 10 s of the bag, else all of it
            start = None if span is None else max(0, self.end_ns - span)
            for _t, t_ns, _d in self.messages([topic], raw=True, start_ns=start):
                last = t_ns if last is None else max(last, t_ns)
            if last is not None:
                return int(last)
        return None

    def first(self, topic: str) -> Any | None:
        """The first decoded message of ``topic``, or None."""
        for _t, _ns, msg in self.messages([topic]):
            return msg
        return None

    def scenario_yaml(self) -> str | None:
        """The resolved scenario YAML stored on ``/rins/scenario``, or None."""
        msg = self.first(T.SCENARIO)
        return None if msg is None else str(msg.data)

    def close(self) -> None:
        self._reader.close()

    def __enter__(self) -> Bag:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _reason(exc: BaseException) -> str:
    text = str(exc).strip() or type(exc).__name__
    return text.splitlines()[0]


# ---------------------------------------------------------------------------- recovery
def recover(path: str | Path) -> dict[str, int]:
    """Make a bag whose writer died (no ``metadata.yaml``, MCAP without its index) readable.

    Reads every complete chunk of the cut-off MCAP file in order and writes them into a
    proper bag at the same place (the damaged file is replaced). Messages of a chunk that
    was never flushed are lost; everything before is kept.

    Returns
    -------
    dict
        Messages recovered per topic.
    """
    p = Path(path)
    files = sorted(p.glob("*.mcap"))
    if not files:
        raise UserError(f"bag {str(p)!r} has no .mcap file to recover")
    tmp = p.with_name(p.name + ".recovering")
    if tmp.exists():
        raise UserError(f"cannot recover {str(p)!r}: {str(tmp)!r} is in the way")
    S.drop_reserve(p)                  # the dead writer's: its room is the recovery's
    writer = BagWriter(tmp)
    try:
        counts = _copy_complete_records(files[0], writer)
        writer.close()
    except BaseException:
        writer._writer.abort()
        import shutil
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    _swap_in(tmp, p, files[0])
    return counts


def _copy_complete_records(src: Path, writer: BagWriter) -> dict[str, int]:
    """Every message of the cut-off MCAP file ``src`` up to its damaged end into
    ``writer`` (topics added as their channels appear); messages per topic."""
    from mcap.exceptions import McapError
    from mcap.reader import make_reader  # noqa: F401  (ensures the mcap package is there)
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader

    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    counts: dict[str, int] = {}
    with src.open("rb") as f:
        # emit_chunks=False: the reader expands the chunks into their records
        reader = StreamReader(f, skip_magic=False, emit_chunks=False)
        try:
            for rec in reader.records:
                if isinstance(rec, Schema):
                    schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    channels[rec.id] = rec
                    _add_recovered_topic(writer, rec, schemas)
                elif isinstance(rec, Message):
                    ch = channels.get(rec.channel_id)
                    if ch is None:
                        continue
                    writer.write_raw(ch.topic, rec.log_time, rec.data)
                    counts[ch.topic] = counts.get(ch.topic, 0) + 1
        except (McapError, EOFError, ValueError, struct.error, OSError):
            pass  # the cut-off end of the file: keep what came before
    return counts


def _swap_in(tmp: Path, p: Path, damaged: Path) -> None:
    """Replace the damaged file with the recovered bag written at ``tmp``: the rosbags
    writer names the file after its directory."""
    new_file = tmp / f"{tmp.name}.mcap"
    damaged.unlink()
    new_file.rename(p / f"{p.name}.mcap")
    meta = (tmp / "metadata.yaml").read_text().replace(f"{tmp.name}.mcap", f"{p.name}.mcap")
    (p / "metadata.yaml").write_text(meta)
    (tmp / "metadata.yaml").unlink()
    tmp.rmdir()


def _add_recovered_topic(writer: BagWriter, ch: Any, schemas: Mapping[int, Any]) -> None:
    spec = TOPICS.get(ch.topic)
    schema = schemas.get(ch.schema_id)
    msgtype = schema.name if schema is not None else (spec.msgtype if spec else None)
    if msgtype is None:
        return
    writer.add_topic(ch.topic, msgtype, spec.qos if spec else SAMPLE_QOS)


__all__: Sequence[str] = [
    "BagWriter", "Bag", "TopicInfo", "TopicSpec", "QosSpec", "TOPICS", "NOT_RECORDED",
    "SAMPLE_QOS", "LATCHED_QOS", "CLOCK_QOS", "ACK_QOS", "DIAGNOSTICS_QOS", "typestore",
    "msg_dir", "cdr_stamp_ns", "has_stamp", "deserialize", "serialize", "message_class", "recover",
    "BagWriteError", "tf_stamp_ns"]
