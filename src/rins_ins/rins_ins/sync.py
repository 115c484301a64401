"""Pairing of the IMU and gimbal streams by exact stamp, with fault handling (ROS-free).

No ``message_filters``: the INS needs exact stamps, bounded memory and an explicit
account of every sample, which a small dedicated synchroniser gives.

Pairing and waiting
-------------------
IMU samples wait in stamp order for the gimbal sample with the *same* stamp. The
oldest waiting IMU sample is released

* paired, as soon as its partner is there;
* unpaired (``STATUS_GIMBAL_MISSING``, counted) when the partner cannot come any
  more (a newer gimbal sample has arrived: each stream is in stamp order), when the
  newest time seen (IMU, gimbal or ``/clock``) is more than ``ins.sync_timeout_s``
  past its stamp, or when more than ``ins.sync_buffer_samples`` IMU samples wait.
  Its gimbal attitude is then interpolated (slerp) between the nearest gimbal
  samples on either side when both exist (exact within a constant-rate turn), else
  predicted from the last gimbal sample with its rate,
  ``q(t) = q_last exp(omega_vi_i (t - t_last))``.

A sample is never paired with a gimbal state of another stamp without the flag.

Faults (each counted and flagged on the outputs it affects)
-----------------------------------------------------------
* duplicate IMU stamp (equal to an accepted one): dropped (``STATUS_DUPLICATE``);
* IMU stamp older than the newest accepted one, by at most ``ins.clock_jump_s``:
  dropped (``STATUS_BACKWARDS``);
* older by more than ``ins.clock_jump_s``: a clock jump back (``STATUS_CLOCK_JUMP``,
  e.g. a replay restarted): the samples waiting are released, and navigation
  restarts from the initial state at the new sample's stamp with its gimbal
  attitude (the new sample only sets the start time; its interval lies before it);
* non-finite IMU value (NaN/inf in rate or acceleration): dropped
  (``STATUS_NONFINITE``); the next valid sample bridges its interval, its interval
  mean standing for both (the stamps give the interval length);
* non-finite gimbal value: dropped (``STATUS_NONFINITE``); its IMU sample is then
  unpaired as above;
* gap: an IMU stamp step longer than ``ins.gap_threshold_periods`` times the nominal
  period (the shortest step seen so far) that no dropped sample explains
  (``STATUS_IMU_GAP``): bridged the same way, the interval mean times the stamp step;
* gimbal duplicates and stray old gimbal samples are dropped silently (they carry
  no information an IMU sample needs); a gimbal stamp older than the newest by more
  than ``ins.clock_jump_s`` discards the gimbal samples of the old epoch.

The interval of every released sample is ``[previous released stamp, its stamp]``;
the increments are the interval means times its length.

Epochs and flags
----------------
An *epoch* is the stream from its start, or from a clock jump back, to the next jump;
:class:`_Epoch` holds its time base, and a jump replaces it whole. A stream that
restarts on its own before the INS does (the gimbal or the truth streams jumping back
first) keeps its new samples for the coming epoch: :class:`_Restartable`, the one home
of that rule, which both the gimbal buffer and :class:`TruthBuffer` are.

The flags of a sample travel with it, in its segment's ``status``; a sample that
leaves no interval of its own hands its flags on, the one way a flag is carried: a
dropped sample (duplicate, backwards, non-finite) to the next sample accepted, the
restart sample (its interval lies before it) to the next sample released. Events not
tied to a sample (a non-finite gimbal sample, a clock jump) are also reported by
:meth:`StreamSync.take_events`, for the next output.
"""
from __future__ import annotations

import enum
import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rins_common.rotation import IDENTITY, quat_from_rotvec, quat_mul, quat_normalize, slerp
from rins_common.units import NS

from .config import InsConfig
from .outputs import (
    STATUS_BACKWARDS,
    STATUS_CLOCK_JUMP,
    STATUS_DUPLICATE,
    STATUS_GIMBAL_MISSING,
    STATUS_IMU_GAP,
    STATUS_NONFINITE,
    Counters,
    TruthSample,
)

# plain tuples: the per-sample path of the node uses no numpy
_IDENTITY = tuple(float(x) for x in IDENTITY)
_ZERO3 = (0.0, 0.0, 0.0)


def _ns(seconds: float) -> int:
    return int(round(seconds * NS))


@dataclass
class Segment:
    """Released samples ready for :meth:`rins_ins.navigator.Navigator.update`.

    Attributes
    ----------
    reset : bool
        True: restart navigation at ``t_ns[0]`` with gimbal ``rot_vehicle_imu0``
        before integrating (a clock jump back).
    rot_vehicle_imu0 : (4,)
        Gimbal attitude at ``t_ns[0]`` (used with ``reset``).
    t_ns : (N+1,) int64
        Interval boundaries; ``t_ns[0]`` is the previous released stamp.
    dtheta_b, dv_b : (N, 3)
        Increments [rad], [m/s] in IMU axes (interval means times the interval).
    rot_vehicle_imu : (N, 4)
        Gimbal attitude at ``t_ns[1:]``.
    status : (N,) int
        ``STATUS_*`` flags of each sample.
    """

    reset: bool
    rot_vehicle_imu0: NDArray
    t_ns: NDArray
    dtheta_b: NDArray
    dv_b: NDArray
    rot_vehicle_imu: NDArray
    status: NDArray

    def __len__(self) -> int:
        return len(self.dtheta_b)


@dataclass
class _Imu:
    t_ns: int
    omega: tuple[float, float, float]
    accel: tuple[float, float, float]
    status: int = 0


@dataclass
class _Gimbal:
    q: tuple[float, float, float, float]   # rot_vehicle_imu, unit
    omega: tuple[float, float, float]      # omega_vi_i [rad/s]


@dataclass
class _Open:
    """The segment being filled."""

    reset: bool
    q0: NDArray
    t: list[int] = field(default_factory=list)
    dth: list[tuple[float, ...]] = field(default_factory=list)
    dv: list[tuple[float, ...]] = field(default_factory=list)
    q: list[NDArray] = field(default_factory=list)
    status: list[int] = field(default_factory=list)


@dataclass
class _Epoch:
    """The IMU stream's time base between two clock jumps back (module docstring)."""

    last_t: int                       # newest released stamp: the next interval's start
    newest_imu: int | None = None     # newest accepted IMU stamp
    now_ns: int | None = None         # newest /clock
    period_ns: int | None = None      # nominal IMU period: the shortest stamp step seen
    restart: bool = False             # its first sample restarts navigation (till released)
    carry: int = 0                    # STATUS_* handed on to the next accepted sample

    @property
    def newest(self) -> int:
        """Newest IMU stamp known: accepted, else released."""
        return self.last_t if self.newest_imu is None else self.newest_imu


class _Restartable:
    """Stamped samples of one stream that may jump back (restart) on its own.

    ``newest`` is the newest stamp seen; ``ahead`` says that the stream has restarted
    before the consumer did, so that what it holds belongs to the epoch the consumer
    is about to begin. Subclasses say what :meth:`_clear` forgets.
    """

    def __init__(self, jump_ns: int):
        self._jump_ns = jump_ns
        self.newest: int | None = None
        self.ahead = False

    def _clear(self) -> None:
        raise NotImplementedError

    def jumped_back(self, t: int) -> bool:
        """``t`` lies more than ``ins.clock_jump_s`` before the newest stamp."""
        return self.newest is not None and self.newest - t > self._jump_ns

    def note(self, t: int) -> None:
        """A time seen on this stream (or on the stream it follows)."""
        self.newest = t if self.newest is None else max(self.newest, t)

    def forget(self) -> None:
        """Forget every sample and the newest time."""
        self._clear()
        self.newest = None

    def restart(self) -> None:
        """A clock jump back (navigation restarts): forget the old epoch's samples, unless
        the stream has already restarted (its new samples are kept)."""
        if not self.ahead:
            self.forget()
        self.ahead = False


class _GimbalBuffer(_Restartable):
    """Gimbal samples by stamp, in arrival (= stamp) order, at most ``max_len``."""

    def __init__(self, jump_ns: int, max_len: int):
        super().__init__(jump_ns)
        self._max = max_len
        self.samples: dict[int, _Gimbal] = {}
        self._order: deque[int] = deque()

    def _clear(self) -> None:
        self.samples.clear()
        self._order.clear()

    def add(self, t: int, g: _Gimbal) -> None:
        self.samples[t] = g
        self._order.append(t)
        if self.newest is None or t > self.newest:   # note(t), inlined (once per sample)
            self.newest = t
        while len(self._order) > self._max:
            self.samples.pop(self._order.popleft(), None)

    def after(self, t: int) -> tuple[int, _Gimbal] | None:
        """The oldest sample newer than ``t``."""
        for tg in self._order:
            if tg > t and tg in self.samples:
                return tg, self.samples[tg]
        return None

    def evict(self, t: int) -> None:
        """Samples at or before a released stamp are no longer needed (unless they belong
        to a restarted stream waiting for the IMU's restart)."""
        while not self.ahead and self._order and self._order[0] <= t:
            self.samples.pop(self._order.popleft(), None)


class StreamSync:
    """Exact-stamp synchroniser of the IMU and gimbal streams (see module docstring).

    Parameters
    ----------
    config : InsConfig
        ``sync_timeout_s``, ``sync_buffer_samples``, ``gap_threshold_periods``,
        ``clock_jump_s``.
    t0_ns : int
        Start of the first interval (0 for a run).
    """

    def __init__(self, config: InsConfig, t0_ns: int = 0):
        self.config = config
        self.counters = Counters()
        self._timeout_ns = _ns(config.sync_timeout_s)
        self._jump_ns = _ns(config.clock_jump_s)
        self._max = int(config.sync_buffer_samples)
        self._pending: deque[_Imu] = deque()
        self._gimbal = _GimbalBuffer(self._jump_ns, self._max)
        self._epoch = _Epoch(last_t=int(t0_ns))
        self._last_g: tuple[int, _Gimbal] = (int(t0_ns), _Gimbal(_IDENTITY, _ZERO3))
        self._segments: list[Segment] = []
        self._open = _Open(False, np.array(_IDENTITY))
        self._open.t.append(int(t0_ns))
        self._events = 0      # STATUS_* of events since the last take_events

    # -- input ------------------------------------------------------------------------
    def add_imu(self, t_ns: int, omega_ib_b: ArrayLike, f_b: ArrayLike) -> None:
        """One IMU message: interval means of rate [rad/s] and specific force [m/s^2]."""
        t = int(t_ns)
        # plain floats: this runs once per sample in the node (no numpy per sample)
        w = tuple(map(float, omega_ib_b))
        a = tuple(map(float, f_b))
        e = self._epoch
        newest = e.last_t if e.newest_imu is None else e.newest_imu   # e.newest, inlined
        # a dropped sample's flags go on the next accepted sample, so they land on the
        # output covering the stream position where it came, whatever the node's batching
        if t == newest:
            e.carry |= STATUS_DUPLICATE
            self.counters.duplicates += 1
            return
        if t < newest:
            if newest - t > self._jump_ns:
                self._clock_jump(t, w, a)
            else:
                e.carry |= STATUS_BACKWARDS
                self.counters.backwards += 1
            return
        e.newest_imu = t
        if not all(map(math.isfinite, w + a)):
            # dropped; the next valid sample bridges its interval (no gap counted)
            self._events |= STATUS_NONFINITE
            self.counters.nonfinite += 1
            e.carry |= STATUS_NONFINITE
            return
        self._pending.append(_Imu(t, w, a, e.carry))
        e.carry = 0
        self._release()

    def add_gimbal(self, t_ns: int, rot_vehicle_imu: ArrayLike, omega_vi_i: ArrayLike) -> None:
        """One gimbal state: ``rot_vehicle_imu`` (x, y, z, w) and ``omega_vi_i`` [rad/s]."""
        t = int(t_ns)
        q = tuple(map(float, rot_vehicle_imu))
        w = tuple(map(float, omega_vi_i))
        gb, e = self._gimbal, self._epoch
        imu = e.last_t if e.newest_imu is None else e.newest_imu      # e.newest, inlined
        if gb.newest is not None and gb.newest - t > self._jump_ns:   # gb.jumped_back(t)
            # the gimbal stream restarted: forget the old epoch; its new samples are
            # kept for the IMU stream's restart unless that has already happened
            ahead = gb.newest - imu <= self._jump_ns
            gb.forget()
            gb.ahead = ahead
        norm = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
        if not all(map(math.isfinite, q + w)) or not norm > 0.0:
            self._events |= STATUS_NONFINITE
            self.counters.nonfinite += 1
            gb.note(t)
            self._release()
            return
        stale = t < e.last_t and not gb.ahead
        # far ahead of the IMU: a sample of an epoch the IMU stream has already left
        future = t - imu > self._jump_ns and not gb.ahead
        if t in gb.samples or stale or future:
            return
        gb.add(t, _Gimbal((q[0] / norm, q[1] / norm, q[2] / norm, q[3] / norm), w))
        self._release()

    def advance(self, now_ns: int) -> None:
        """Simulated time from ``/clock`` (clock jumps back are flagged and counted)."""
        now = int(now_ns)
        e = self._epoch
        if e.now_ns is not None and e.now_ns - now > self._jump_ns:
            self._events |= STATUS_CLOCK_JUMP
            self.counters.clock_jumps += 1
            e.now_ns = now
        else:
            e.now_ns = now if e.now_ns is None else max(e.now_ns, now)
        self._release()

    def flush(self) -> None:
        """Release every waiting sample now (end of stream)."""
        while self._pending:
            self._emit(self._pending.popleft(), None)

    # -- output -----------------------------------------------------------------------
    def take(self) -> list[Segment]:
        """Segments released since the last call (possibly empty)."""
        self._close_open()
        out, self._segments = self._segments, []
        return out

    def take_events(self) -> int:
        """``STATUS_*`` flags of the events seen since the last call (and reset them)."""
        ev, self._events = self._events, 0
        return ev

    @property
    def pending(self) -> int:
        """IMU samples waiting for their gimbal partner."""
        return len(self._pending)

    @property
    def now_ns(self) -> int | None:
        """Newest ``/clock`` time seen (None before the first)."""
        return self._epoch.now_ns

    @property
    def period_ns(self) -> int | None:
        """Nominal IMU period: the shortest stamp step seen so far (None before two)."""
        return self._epoch.period_ns

    @property
    def newest_released_ns(self) -> int:
        """Stamp of the newest released (consumed) IMU sample."""
        return self._epoch.last_t

    # -- internals --------------------------------------------------------------------
    def _release(self) -> None:
        gb, pending = self._gimbal, self._pending
        # the wait is measured in the newest stamp received on either stream (not in
        # /clock: it leads the samples it releases by a whole clock step)
        a, b = self._epoch.newest_imu, gb.newest
        horizon = b if a is None else (a if b is None else max(a, b))
        while pending:
            s = pending[0]
            g = gb.samples.get(s.t_ns)
            if g is not None:
                self._emit(pending.popleft(), g)
                continue
            late = gb.newest is not None and gb.newest > s.t_ns
            expired = horizon is not None and horizon - s.t_ns > self._timeout_ns
            if late or expired or len(pending) > self._max:
                self._emit(pending.popleft(), None)
                continue
            break

    def _gimbal_for(self, t: int) -> NDArray:
        """Interpolated or predicted gimbal attitude for an unpaired stamp."""
        t0, g0 = self._last_g
        after = self._gimbal.after(t)
        if after is not None and t0 < t:
            t1, g1 = after
            return slerp(np.array(g0.q), np.array(g1.q), np.array((t - t0) / (t1 - t0)))
        return quat_mul(np.array(g0.q), quat_from_rotvec(np.array(g0.omega) * ((t - t0) / NS)))

    def _emit(self, s: _Imu, g: _Gimbal | None) -> None:
        status = s.status
        if g is None:
            q = self._gimbal_for(s.t_ns)
            status |= STATUS_GIMBAL_MISSING
            self.counters.gimbal_missing += 1
            g_used = _Gimbal(tuple(map(float, q)), _ZERO3)
        else:
            q = g.q
            g_used = g
            self._last_g = (s.t_ns, g)
        self.counters.imu_samples += 1
        e = self._epoch
        if e.restart:
            self._restart_at(s, q, g_used)
            return
        dt = s.t_ns - e.last_t
        bridged = bool(status & STATUS_NONFINITE)
        if e.period_ns is not None and not bridged \
                and dt > self.config.gap_threshold_periods * e.period_ns:
            status |= STATUS_IMU_GAP
            self.counters.gaps += 1
        if not bridged:
            e.period_ns = dt if e.period_ns is None else min(e.period_ns, dt)
        dt_s = dt / NS
        o = self._open
        o.t.append(s.t_ns)
        o.dth.append(tuple(x * dt_s for x in s.omega))
        o.dv.append(tuple(x * dt_s for x in s.accel))
        o.q.append(q)
        o.status.append(status)
        e.last_t = s.t_ns
        self._gimbal.evict(s.t_ns)

    def _restart_at(self, s: _Imu, q: tuple | NDArray, g_used: _Gimbal) -> None:
        """The restart sample, released: it opens a reset segment at its stamp (its
        interval lies before it, so it only sets time and gimbal) and hands its own
        flags on to the next sample released."""
        self._epoch.restart = False
        self._close_open()
        self._open = _Open(True, np.array(q, dtype=float))
        self._open.t.append(s.t_ns)
        self._last_g = (s.t_ns, g_used)
        if self._pending:
            self._pending[0].status |= s.status
        else:
            self._epoch.carry |= s.status
        self._gimbal.evict(s.t_ns)

    def _close_open(self) -> None:
        o = self._open
        if len(o.t) > 1 or o.reset:
            n = len(o.t) - 1
            self._segments.append(Segment(
                reset=o.reset, rot_vehicle_imu0=o.q0, t_ns=np.array(o.t, dtype=np.int64),
                dtheta_b=np.array(o.dth, dtype=float).reshape(n, 3),
                dv_b=np.array(o.dv, dtype=float).reshape(n, 3),
                rot_vehicle_imu=np.array(o.q, dtype=float).reshape(n, 4),
                status=np.array(o.status, dtype=np.int64)))
        self._open = _Open(False, np.array(self._last_g[1].q))
        self._open.t.append(self._epoch.last_t)

    def _clock_jump(self, t: int, w: tuple, a: tuple) -> None:
        """A jump back: release what waits, then begin a new epoch at the new sample's
        stamp.

        The new sample waits for its gimbal partner like any other; released, it
        opens a reset segment.
        """
        self._events |= STATUS_CLOCK_JUMP
        # one restart, one count: when /clock has already jumped back into the new epoch
        # (it lags the old samples by more than clock_jump_s), advance() counted it
        e = self._epoch
        clock_jumped = e.now_ns is not None and e.newest_imu is not None \
            and e.newest_imu - e.now_ns > self._jump_ns
        if not clock_jumped:
            self.counters.clock_jumps += 1
        self.flush()
        self._close_open()
        # the old epoch's gimbal samples may pair no more (unless they are the new one's)
        self._gimbal.restart()
        # the old epoch's /clock would expire all: the new one starts without
        self._epoch = _Epoch(last_t=t, newest_imu=t, restart=True)
        self._pending.append(_Imu(t, w, a, STATUS_CLOCK_JUMP))
        self._release()


class TruthState(enum.Enum):
    """What :meth:`TruthBuffer.find` knows of the truth at a stamp."""

    FOUND = "found"       #: the truth is there (exact or interpolated)
    WAIT = "wait"         #: not there yet, and it may still come
    MISSING = "missing"   #: not there, and the newest time seen is past the timeout


@dataclass(frozen=True)
class TruthLookup:
    """The result of :meth:`TruthBuffer.find`: a state, and the truth when FOUND."""

    state: TruthState
    sample: TruthSample | None = None


_WAIT = TruthLookup(TruthState.WAIT)
_MISSING = TruthLookup(TruthState.MISSING)


class TruthBuffer(_Restartable):
    """Truth (``/rins/truth/fix`` + ``/rins/truth/odom``) for the INS output stamps.

    Truth for a stamp is the fix and odometry of that exact stamp; when one of them
    has no sample there but samples on both sides (a different truth rate), it is
    interpolated linearly (position, velocity) and by slerp (attitude): the moored
    vehicle's truth is constant, so this is exact for it. :meth:`find` says WAIT while
    the truth may still come, and MISSING once the newest time seen is more than
    ``ins.sync_timeout_s`` past the stamp.

    Parameters
    ----------
    config : InsConfig
        ``sync_timeout_s``, ``sync_buffer_samples`` (bound per stream) and
        ``clock_jump_s`` (a truth stamp this much older than the newest: a restart).
    """

    def __init__(self, config: InsConfig):
        super().__init__(_ns(config.clock_jump_s))
        self._timeout_ns = _ns(config.sync_timeout_s)
        self._max = int(config.sync_buffer_samples)
        self._fix: dict[int, tuple[float, float, float]] = {}
        self._odom: dict[int, tuple[NDArray, NDArray]] = {}

    def _clear(self) -> None:
        self._fix.clear()
        self._odom.clear()

    def add_fix(self, t_ns: int, lat_rad: float, lon_rad: float, height_m: float) -> None:
        """Truth position at ``t_ns`` [rad, rad, m]."""
        self._put(self._fix, int(t_ns), (float(lat_rad), float(lon_rad), float(height_m)))

    def add_odom(self, t_ns: int, rot_n_vehicle: ArrayLike, vel_n: ArrayLike) -> None:
        """Truth attitude (base_link -> ENU) and ENU velocity [m/s] at ``t_ns``."""
        self._put(self._odom, int(t_ns), (quat_normalize(np.asarray(rot_n_vehicle, float)),
                                           np.asarray(vel_n, dtype=float).copy()))

    def advance(self, now_ns: int) -> None:
        """Simulated time (``/clock``, newest IMU stamp): bounds the wait."""
        self.note(int(now_ns))

    def _put(self, d: dict, t: int, v) -> None:
        if not all(np.all(np.isfinite(x)) for x in v):
            return
        if self.jumped_back(t):
            # a replay restarted: the old epoch's truth would shadow the new one
            self.forget()
            self.ahead = True
        d[t] = v
        self.note(t)
        while len(d) > self._max:
            d.pop(min(d))

    @staticmethod
    def _at(d: dict, t: int):
        if t in d:
            return d[t], None, 0.0
        lo = [k for k in d if k < t]
        hi = [k for k in d if k > t]
        if not lo or not hi:
            return None, None, 0.0
        a, b = max(lo), min(hi)
        return d[a], d[b], (t - a) / (b - a)

    def find(self, t_ns: int) -> TruthLookup:
        """The truth at ``t_ns``: FOUND with its :class:`TruthSample`, WAIT or MISSING."""
        t = int(t_ns)
        fa, fb, ff = self._at(self._fix, t)
        oa, ob, fo = self._at(self._odom, t)
        if fa is None or oa is None:
            if self.newest is not None and self.newest - t > self._timeout_ns:
                return _MISSING
            return _WAIT
        pos = fa if fb is None else tuple(x + ff * (y - x) for x, y in zip(fa, fb))
        if ob is None:
            q, v = oa
        else:
            q = slerp(oa[0], ob[0], np.array(fo))
            v = oa[1] + fo * (ob[1] - oa[1])
        return TruthLookup(TruthState.FOUND,
                           TruthSample(pos[0], pos[1], pos[2], vel_n=v, rot_n_vehicle=q))

    def prune(self, before_ns: int) -> None:
        """Forget truth older than the last sample before ``before_ns`` (kept for brackets)."""
        for d in (self._fix, self._odom):
            old = sorted(k for k in d if k < before_ns)
            for k in old[:-1]:
                del d[k]


__all__ = ["StreamSync", "Segment", "TruthBuffer", "TruthLookup", "TruthState"]
