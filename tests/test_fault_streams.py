"""Fault suite, part 2: faulty IMU/gimbal streams into a real INS node process.

The INS node runs as ``ros2 run`` starts it (the installed ``ins_node`` console script)
on a private ROS domain. A test-side node on a private rclpy ``Context`` plays the
producers: it drives ``/clock`` one simulated second at a time and publishes the IMU
and gimbal messages of that second (computed by the cores: ``rins_kinematics.truth`` for
exact increments, ``rins_kinematics.schedule`` for the gimbal), then the truth, and waits
for the INS's flow-control ack. One fault is injected per test, in the middle of a
constant-rate turn:

============== ==================================================================
fault          how it is injected
============== ==================================================================
nan            one IMU sample's angular rate is NaN
inf            one IMU sample's specific force is +inf
gap            N = 3 consecutive IMU and gimbal samples are never published
duplicate      one IMU message is published twice
backwards      after sample k, sample k-3 (0.15 s older) is published again
gimbal-missing one gimbal sample is never published
clock-jump     after 4 s the producers restart from t = 0 (a replay restarted)
============== ==================================================================

Each test checks what docs/reliability.md promises, following rins_ins/sync.py:
detected (the ``STATUS_*`` flag on the NavError covering the fault and only there),
counted (the NavError counter and the ``/diagnostics`` values), reported (a WARN
diagnostic naming the event), handled as documented (the node's errors equal those of
the ROS-free core on the same faulty stream, and stay within a justified bound of the
clean run), and the node keeps running and publishing until it is stopped.
"""
from __future__ import annotations

import math
import signal
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

rclpy = pytest.importorskip("rclpy")
pytest.importorskip("rins_msgs.msg")  # built by ./rins (colcon)

from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import Imu, NavSatFix

from rins_common import topics
from rins_common.site import Site
from rins_common.testing import header_stamp_ns, spin_until
from rins_common.timing import sample_times_ns
from rins_common.units import DEG_H, NS
from rins_ins import outputs
from rins_ins.config import InsConfig
from rins_ins.navigator import Navigator
from rins_ins.sync import StreamSync
from rins_kinematics.schedule import yuan16
from rins_kinematics.truth import Truth
from rins_msgs.msg import FlowAck, GimbalState, NavError

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[1]
INS_NODE = ROOT / "install" / "rins_ins" / "lib" / "rins_ins" / "ins_node"
RATE_HZ = 20.0
PER_S = int(RATE_HZ)
SECONDS = 6
# yuan16 with 2 s stops: the first turn (180 deg about U at 12 deg/s) spans [2, 17] s,
# so every fault below lands in a constant-rate turn, the hard case for bridging.
SCHED = yuan16(stop_s=2.0)
SITE = Site(36.0, 127.0, 0.0)
GYRO_BIAS_X_DEG_H = 0.01           # a non-zero error, so the errors are not all zero
FAULT = 70                         # 0-based index: stamp k = 71 at 3.55 s, in (3 s, 4 s]
FAULT_SECOND = 4                   # the output (NavError at 4 s) that covers it
GAP_SAMPLES = 3

SAMPLE_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                        depth=topics.SAMPLE_QUEUE_DEPTH, durability=DurabilityPolicy.VOLATILE)
CLOCK_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                       depth=100)
ACK_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                     depth=1000)


# ------------------------------------------------------------------ the faulty streams
@dataclass(frozen=True)
class Msg:
    """One message to publish: ``kind`` imu or gimbal, stamp, and its two vectors."""

    kind: str
    t_ns: int
    a: tuple          # imu: rate [rad/s];  gimbal: rot_vehicle_imu (x, y, z, w)
    b: tuple          # imu: specific force [m/s^2];  gimbal: omega_vi_i [rad/s]
    second: int       # the simulated second (clock step) it is published in


def clean_stream(seconds: int = SECONDS) -> tuple[np.ndarray, list[Msg]]:
    """Stamps t_0..t_N and the messages of a fault-free run (IMU then gimbal per stamp)."""
    n = seconds * PER_S
    t = sample_times_ns(RATE_HZ, 0, n + 1)
    dth, dv = Truth(SCHED, SITE).increments(t)
    dt = np.diff(t)[:, None] / NS
    dth[:, 0] += GYRO_BIAS_X_DEG_H * DEG_H * dt[:, 0]
    w, f = dth / dt, dv / dt
    g = SCHED.state(t[1:])
    msgs = []
    for i in range(n):
        sec = i // PER_S + 1
        msgs.append(Msg("imu", int(t[i + 1]), tuple(w[i]), tuple(f[i]), sec))
        msgs.append(Msg("gimbal", int(t[i + 1]), tuple(g.rot_vehicle_imu[i]),
                        tuple(g.omega_vi_i[i]), sec))
    return t, msgs


def _index(msgs: list[Msg], kind: str, i: int) -> int:
    """Position in ``msgs`` of the ``kind`` message of sample ``i`` (0-based)."""
    stamp = int(sample_times_ns(RATE_HZ, i + 1, i + 2)[0])
    return next(j for j, m in enumerate(msgs) if m.kind == kind and m.t_ns == stamp)


def faulty_stream(fault: str) -> list[Msg]:
    """The clean messages with one fault injected (see the module docstring)."""
    _, msgs = clean_stream()
    msgs = list(msgs)
    if fault == "nan":
        j = _index(msgs, "imu", FAULT)
        m = msgs[j]
        msgs[j] = Msg("imu", m.t_ns, (math.nan, m.a[1], m.a[2]), m.b, m.second)
    elif fault == "inf":
        j = _index(msgs, "imu", FAULT)
        m = msgs[j]
        msgs[j] = Msg("imu", m.t_ns, m.a, (m.b[0], m.b[1], math.inf), m.second)
    elif fault == "gap":
        drop = {int(x) for x in sample_times_ns(RATE_HZ, FAULT + 1, FAULT + 1 + GAP_SAMPLES)}
        msgs = [m for m in msgs if m.t_ns not in drop]
    elif fault == "duplicate":
        j = _index(msgs, "imu", FAULT)
        msgs.insert(j + 1, msgs[j])
    elif fault == "backwards":
        j = _index(msgs, "gimbal", FAULT)
        old = msgs[_index(msgs, "imu", FAULT - 3)]
        msgs.insert(j + 1, Msg("imu", old.t_ns, old.a, old.b, msgs[j].second))
    elif fault == "gimbal-missing":
        del msgs[_index(msgs, "gimbal", FAULT)]
    elif fault == "clock-jump":
        # 4 s, then the producers start over: seconds 1..3 again, published as 5..7
        _, again = clean_stream(3)
        msgs = [m for m in msgs if m.second <= 4]
        msgs += [Msg(m.kind, m.t_ns, m.a, m.b, m.second + 4) for m in again]
    else:
        raise AssertionError(fault)
    return msgs


# ------------------------------------------------------------------ the core's answer
def core_errors(msgs: list[Msg]) -> dict[int, list[dict]]:
    """NavError values of the ROS-free core (StreamSync + Navigator) for ``msgs``:
    ``{stamp_ns: [errors of each epoch]}``. The node must give the same numbers."""
    cfg = InsConfig()
    sync = StreamSync(cfg)
    for m in msgs:
        if m.kind == "imu":
            sync.add_imu(m.t_ns, m.a, m.b)
        else:
            sync.add_gimbal(m.t_ns, m.a, m.b)
    sync.flush()
    nav = Navigator(SITE, cfg)
    out: dict[int, list[dict]] = {}
    truth = outputs.TruthSample(SITE.lat_rad, SITE.lon_rad, SITE.height_m)
    for seg in sync.take():
        if seg.reset:
            nav.reset(int(seg.t_ns[0]), seg.rot_vehicle_imu0)
        if len(seg) == 0:
            continue
        sol = nav.update(seg.t_ns, seg.dtheta_b, seg.dv_b, seg.rot_vehicle_imu)
        e = outputs.nav_errors(sol.lat_rad, sol.lon_rad, sol.height_m, sol.vel_n,
                               sol.rot_n_vehicle, truth)
        for m, t in enumerate(sol.t_ns.tolist()):
            out.setdefault(int(t), []).append({k: np.asarray(v)[m] for k, v in e.items()})
    return out


# ------------------------------------------------------------------ the harness
def set_stamp(msg, t_ns: int) -> None:
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(t_ns), NS)


class Producers:
    """Test-side node: /clock, IMU, gimbal and truth publishers; records the INS."""

    def __init__(self, context):
        self.node = n = rclpy.create_node("fault_producers", context=context)
        self.clock = n.create_publisher(ClockMsg, topics.CLOCK, CLOCK_QOS)
        self.imu = n.create_publisher(Imu, topics.IMU_RAW, SAMPLE_QOS)
        self.gimbal = n.create_publisher(GimbalState, topics.GIMBAL_STATE, SAMPLE_QOS)
        self.tfix = n.create_publisher(NavSatFix, topics.TRUTH_FIX, SAMPLE_QOS)
        self.todom = n.create_publisher(Odometry, topics.TRUTH_ODOM, SAMPLE_QOS)
        self.errors: list[NavError] = []
        self.fixes: list[NavSatFix] = []
        self.diags: list[DiagnosticArray] = []
        self.acks: list[FlowAck] = []
        n.create_subscription(NavError, topics.INS_ERROR, self.errors.append, SAMPLE_QOS)
        n.create_subscription(NavSatFix, topics.INS_FIX, self.fixes.append, SAMPLE_QOS)
        n.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self.diags.append,
                              SAMPLE_QOS)
        n.create_subscription(FlowAck, topics.FLOW_ACK, self.acks.append, ACK_QOS)

    def connected(self) -> bool:
        return (all(p.get_subscription_count() >= 1
                    for p in (self.clock, self.imu, self.gimbal, self.tfix, self.todom))
                and self.node.count_publishers(topics.INS_ERROR) >= 1
                and any(a.node == "ins" and a.stamp_ns == -1 for a in self.acks))

    def publish_clock(self, t_ns: int) -> None:
        msg = ClockMsg()
        msg.clock.sec, msg.clock.nanosec = divmod(int(t_ns), NS)
        self.clock.publish(msg)

    def publish(self, m: Msg) -> None:
        if m.kind == "imu":
            msg = Imu()
            msg.header.frame_id = topics.FRAME_IMU
            set_stamp(msg, m.t_ns)
            v, a = msg.angular_velocity, msg.linear_acceleration
            v.x, v.y, v.z = (float(x) for x in m.a)
            a.x, a.y, a.z = (float(x) for x in m.b)
            msg.orientation_covariance[0] = -1.0
            self.imu.publish(msg)
        else:
            msg = GimbalState()
            set_stamp(msg, m.t_ns)
            o, w = msg.orientation, msg.omega_vb_imu
            o.x, o.y, o.z, o.w = (float(x) for x in m.a)
            w.x, w.y, w.z = (float(x) for x in m.b)
            self.gimbal.publish(msg)

    def publish_truth(self, t_ns: int) -> None:
        """The moored vehicle: site position, level, heading east (rot_n_vehicle = I)."""
        fix = NavSatFix()
        set_stamp(fix, t_ns)
        fix.latitude, fix.longitude, fix.altitude = (SITE.latitude_deg, SITE.longitude_deg,
                                                     SITE.height_m)
        self.tfix.publish(fix)
        od = Odometry()
        set_stamp(od, t_ns)
        od.pose.pose.orientation.w = 1.0
        self.todom.publish(od)


@dataclass
class Result:
    errors: list[NavError]
    fixes: list[NavSatFix]
    diags: list[DiagnosticArray]
    alive_at_end: bool
    exit_code: int
    log: str


@pytest.fixture
def ctx(ros_context):
    """A private rclpy Context on a private, localhost-only domain."""
    return ros_context


def feed_ins(ctx, ros_domain, msgs: list[Msg]) -> Result:
    """Start the INS node process, play ``msgs`` second by second, stop it with SIGINT."""
    if not INS_NODE.exists():
        pytest.skip(f"{INS_NODE} is not built (./rins builds it)")
    proc = subprocess.Popen([str(INS_NODE)], env=ros_domain.env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)
    prod = Producers(ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(prod.node)
    try:
        assert spin_until(ex, prod.connected, 30.0), "the INS node did not come up"
        seconds = sorted({m.second for m in msgs})
        epoch_start = 0
        prod.publish_clock(0)
        for sec in seconds:
            batch = [m for m in msgs if m.second == sec]
            imu_stamps = [m.t_ns for m in batch if m.kind == "imu"]
            if imu_stamps and imu_stamps[0] < (sec - 1 - epoch_start) * NS:
                epoch_start = sec - 1            # the producers restarted from t = 0
            t_clock = (sec - epoch_start) * NS
            n_acks = len(prod.acks)
            prod.publish_clock(t_clock)
            for m in batch:
                prod.publish(m)
            prod.publish_truth(t_clock)
            last = max(imu_stamps)
            assert spin_until(ex, lambda: any(a.node == "ins" and a.stamp_ns >= last
                                              for a in prod.acks[n_acks:])), (
                f"no ack for {last} ns at second {sec}",
                [(a.stamp_ns, a.count) for a in prod.acks[-3:]])
        end = (seconds[-1] - epoch_start) * NS
        prod.publish_clock(end + NS)
        assert spin_until(ex, lambda: len(prod.errors) >= len(seconds)  # 1 Hz outputs
                          and header_stamp_ns(prod.errors[-1]) == end), (
            [header_stamp_ns(e) for e in prod.errors])
        spin_until(ex, lambda: False, timeout_s=0.3)   # stragglers would show here
        alive = proc.poll() is None
    finally:
        ex.shutdown()
        prod.node.destroy_node()
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
        try:
            out, _ = proc.communicate(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, _ = proc.communicate()
    return Result(prod.errors, prod.fixes, prod.diags, alive, proc.returncode, out)


# ------------------------------------------------------------------ the tests
FLAG = {"nan": NavError.STATUS_NONFINITE, "inf": NavError.STATUS_NONFINITE,
        "gap": NavError.STATUS_IMU_GAP, "duplicate": NavError.STATUS_DUPLICATE,
        "backwards": NavError.STATUS_BACKWARDS,
        "gimbal-missing": NavError.STATUS_GIMBAL_MISSING,
        "clock-jump": NavError.STATUS_CLOCK_JUMP}
COUNTER = {"nan": ("nonfinite", 1), "inf": ("nonfinite", 1), "gap": ("gaps", 1),
           "duplicate": ("duplicates", 1), "backwards": ("backwards", 1),
           "gimbal-missing": ("gimbal_missing", 1), "clock-jump": ("clock_jumps", 1)}
COUNTERS = ("gaps", "duplicates", "nonfinite", "backwards", "gimbal_missing")


def diag_values(d: DiagnosticArray) -> dict[str, str]:
    return {kv.key: kv.value for kv in d.status[0].values}


def check_common(res: Result, fault: str, msgs: list[Msg]) -> None:
    """Flag, counters, diagnostics, liveness and the core's numbers."""
    flag, (counter, count) = FLAG[fault], COUNTER[fault]
    stamps = [header_stamp_ns(e) for e in res.errors]
    # the node kept running and publishing: one NavError per simulated second, in order
    assert res.alive_at_end, res.log
    assert res.exit_code == 0, res.log
    assert "Traceback" not in res.log, res.log
    assert len(res.fixes) == len(res.errors)
    # counted: the counter on the last NavError (and in /diagnostics), the others zero
    last = res.errors[-1]
    for c in COUNTERS:
        assert getattr(last, c) == (count if c == counter else 0), (c, res.errors[-1])
    values = diag_values(res.diags[-1])
    assert values[counter] == str(count), values
    assert int(values["imu_samples"]) == last.imu_samples
    # reported: a WARN diagnostic naming the event
    name = outputs.STATUS_NAMES[flag]
    warn = [d for d in res.diags if d.status[0].level == b"\x01"]
    assert warn and all(name in d.status[0].message for d in warn), [
        (d.status[0].level, d.status[0].message) for d in res.diags]
    assert all(d.status[0].level in (b"\x00", b"\x01") for d in res.diags)
    # handled as documented: the node's errors are the core's on the same stream
    ref = core_errors(msgs)
    seen: dict[int, int] = {}
    for e in res.errors:
        t = header_stamp_ns(e)
        r = ref[t][seen.get(t, 0)]
        seen[t] = seen.get(t, 0) + 1
        # the node navigates in other chunks than the core: chunking invariance (1e-12
        # relative, rins_ins tests) on errors of micrometres to metres gives 1e-9 m
        assert_allclose([e.lat_error_m, e.lon_error_m], [r["lat_error_m"], r["lon_error_m"]],
                        rtol=1e-9, atol=1e-9, err_msg=f"t = {t / NS} s")
    assert len(stamps) == sum(len(v) for v in ref.values())


@pytest.mark.parametrize("fault", ["nan", "inf", "gap", "duplicate", "backwards",
                                   "gimbal-missing"])
def test_fault_in_stream(ctx, ros_domain, fault):
    msgs = faulty_stream(fault)
    res = feed_ins(ctx, ros_domain, msgs)
    check_common(res, fault, msgs)
    flag = FLAG[fault]
    stamps = [header_stamp_ns(e) for e in res.errors]
    assert stamps == [s * NS for s in range(1, SECONDS + 1)]
    # detected: flagged on the output that covers the fault, and only there
    flagged = [header_stamp_ns(e) // NS for e in res.errors if e.status & flag]
    assert flagged == [FAULT_SECOND], [(header_stamp_ns(e) / NS, e.status) for e in res.errors]
    others = [e.status for e in res.errors if header_stamp_ns(e) // NS != FAULT_SECOND]
    assert all(s == NavError.STATUS_OK for s in others), others
    # consumed samples: every published valid sample (a dropped one is not consumed)
    lost = {"gap": GAP_SAMPLES, "nan": 1, "inf": 1}.get(fault, 0)
    assert res.errors[-1].imu_samples == SECONDS * PER_S - lost
    # handled: bridging (nan, inf, gap) and the interpolated gimbal (gimbal-missing) stay
    # close to the clean run; a dropped duplicate or backwards sample changes nothing.
    clean = core_errors(clean_stream()[1])
    final_clean = clean[SECONDS * NS][0]
    e = res.errors[-1]
    d = math.hypot(e.lat_error_m - final_clean["lat_error_m"],
                   e.lon_error_m - final_clean["lon_error_m"])
    if fault in ("duplicate", "backwards", "gimbal-missing"):
        # nothing lost: the same increments (the slerp between the neighbouring gimbal
        # samples is exact in a constant-rate turn), the same result to rounding
        assert d < 1e-9, d
    else:
        # a bridged interval uses the next sample's mean rate: in the turn the Earth-rate
        # components swing by omega_turn * dt = 0.01 rad per sample, so the attitude is
        # off by at most omega_ie * 0.01 rad * (N+1) * dt ~ 1e-7 rad; its tilt times g
        # over the 2.5 s left gives < 1e-6 m * 5: bound 1e-5 m (the errors are ~1e-3 m).
        assert d < 1e-5, d


def test_clock_jump_back_restarts_navigation(ctx, ros_domain):
    """A replay restarted: flagged once, navigation restarts at the new time and the
    second epoch's outputs are those of a fresh INS started there."""
    msgs = faulty_stream("clock-jump")
    res = feed_ins(ctx, ros_domain, msgs)
    stamps = [header_stamp_ns(e) // NS for e in res.errors]
    assert stamps == [1, 2, 3, 4, 1, 2, 3], stamps
    jumped = [i for i, e in enumerate(res.errors) if e.status & NavError.STATUS_CLOCK_JUMP]
    assert jumped == [4], [(header_stamp_ns(e) / NS, e.status) for e in res.errors]
    assert res.errors[4].status == NavError.STATUS_CLOCK_JUMP, res.errors[4].status
    assert all(e.status == NavError.STATUS_OK for i, e in enumerate(res.errors) if i != 4), [
        e.status for e in res.errors]
    # counted once (not once per stream or per topic): diagnostics carry clock_jumps
    values = diag_values(res.diags[-1])
    assert values["clock_jumps"] == "1", values
    assert all(getattr(res.errors[-1], c) == 0 for c in COUNTERS)
    name = outputs.STATUS_NAMES[NavError.STATUS_CLOCK_JUMP]
    assert any(name in d.status[0].message for d in res.diags)
    assert res.alive_at_end and res.exit_code == 0, res.log
    # the second epoch equals a fresh INS started at its first sample (the core's reset)
    ref = core_errors(msgs)
    for e in res.errors[4:]:
        r = ref[header_stamp_ns(e)][-1]
        assert_allclose([e.lat_error_m, e.lon_error_m], [r["lat_error_m"], r["lon_error_m"]],
                        rtol=1e-9, atol=1e-9, err_msg=str([(header_stamp_ns(x) / NS, x.status)
                                                           for x in res.errors]))
    # and it has truth again (the truth buffer of the old epoch must not hide it)
    assert not any(e.status & NavError.STATUS_NO_TRUTH for e in res.errors)


# ------------------------------------------------------------------ the core, ROS-free
@pytest.mark.parametrize("clock_first", [True, False])
def test_core_counts_a_restart_once(clock_first):
    """A replay restarted shows on /clock and on the IMU stream: one event, one count."""
    sync = StreamSync(InsConfig())
    msgs = faulty_stream("clock-jump")
    restarted = False
    for m in msgs:
        if m.second == 5 and not restarted:
            restarted = True
            if clock_first:
                sync.advance(NS)
        if m.kind == "imu":
            sync.add_imu(m.t_ns, m.a, m.b)
        else:
            sync.add_gimbal(m.t_ns, m.a, m.b)
        if m.second <= 4 and m.kind == "gimbal" and m.t_ns % NS == 0:
            sync.advance(m.t_ns)
        if restarted and not clock_first:
            sync.advance(NS)
    assert sync.counters.clock_jumps == 1


def test_core_truth_of_a_new_epoch_is_found():
    """After a restart the truth buffer holds the new epoch's truth, whichever comes
    first: the INS's restart() or the truth streams' own jump back."""
    from rins_ins.sync import TruthBuffer, TruthState

    q = np.array([0.0, 0.0, 0.0, 1.0])
    for truth_first in (False, True):
        tb = TruthBuffer(InsConfig())
        for s in range(1, 5):
            tb.add_fix(s * NS, 0.6, 2.2, float(s))
            tb.add_odom(s * NS, q, [0.0, 0.0, 0.0])
        tb.advance(4 * NS)
        if truth_first:
            tb.add_fix(NS, 0.6, 2.2, 10.0)
            tb.add_odom(NS, q, [0.0, 0.0, 0.0])
            tb.restart()
        else:
            tb.restart()
            assert tb.find(NS).state is TruthState.WAIT   # wait for it: not missing
            tb.add_fix(NS, 0.6, 2.2, 10.0)
            tb.add_odom(NS, q, [0.0, 0.0, 0.0])
        r = tb.find(NS)
        assert r.state is TruthState.FOUND and r.sample.height_m == 10.0
