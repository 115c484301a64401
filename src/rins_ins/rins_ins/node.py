"""The INS node: pairs the IMU and gimbal streams, navigates, publishes (a thin layer).

Parameters (read-only, declared with descriptors and ranges):

* the ``ins.*`` keys without their prefix: ``output_rate_hz``, ``nav_frame``,
  ``vertical``, ``initial_attitude_error_arcsec``, ``initial_velocity_error_m_s``,
  ``initial_position_error_m``, ``sync_timeout_s``, ``sync_buffer_samples``,
  ``gap_threshold_periods``, ``clock_jump_s`` (:data:`rins_ins.config.SECTION`);
* ``site.*`` (:data:`rins_common.site.SECTION`): initial truth and height reference;
* ``initial.*`` (:data:`INITIAL_SECTION`, node parameters, not scenario keys): the initial
  state the INS is given, as a real one is at start (the orchestrator passes the vehicle's
  true state at t = 0 on a moving vehicle, ``rins_tools.params``); unset (the default),
  the site at rest, level, heading east. All five or none.
* ``initial_gimbal.rotvec_rad`` (:data:`GIMBAL0_SECTION`): the gimbal's attitude at t = 0
  when servo settling errors start the joints off zero; unset, gimbal zero.

A bad value: one error line, exit status 2.

Topics (QoS from :mod:`rins_common.topics`; sample and output topics RELIABLE,
KEEP_LAST ``SAMPLE_QUEUE_DEPTH``, VOLATILE):

* subscribes ``/rins/imu/data_raw`` (sensor_msgs/Imu: interval means, multiplied by the
  stamp step to get the increments back), ``/rins/gimbal/state`` (rins_msgs/GimbalState:
  ``orientation`` = rot_vehicle_imu, ``omega_vb_imu``), ``/rins/truth/fix``,
  ``/rins/truth/odom`` and ``/clock`` (RELIABLE, KEEP_LAST 5000); with
  ``height_reference: external`` also ``/rins/aiding/height`` (geometry_msgs/PointStamped,
  ``point.z`` [m], one per IMU sample at its stamp): an IMU sample waits for the reading
  of its stamp before it enters the synchroniser (so the pairing does not depend on the
  arrival order), and goes on without it (NaN: the height loop coasts) only when the
  input falls silent;
* publishes at ``output_rate_hz`` (stamps ``t_j = round(j * 1e9 / rate)``):
  ``/rins/ins/fix`` (NavSatFix), ``/rins/ins/odom`` (Odometry), ``/rins/ins/imu`` (Imu,
  base_link, with orientation), ``/rins/ins/error`` (rins_msgs/NavError, once the truth
  for the stamp is known or known to be missing), and ``/diagnostics``
  (diagnostic_msgs/DiagnosticArray, the counters, at most once per simulated second);
* with ``alignment: gyrocompass``: ``/rins/ins/alignment`` (rins_msgs/Alignment, latched:
  RELIABLE, TRANSIENT_LOCAL, depth 1), once per alignment, when the truth at its end is
  known: the aligned attitude, its errors against the truth, the filter's 1-sigma;
* ``/rins/flow/ack`` (rins_msgs/FlowAck, RELIABLE, depth 1000): the consumer side of the
  flow control: ``stamp_ns = -1, count = 0`` every 0.2 s of wall time until the first
  IMU sample is consumed, then ``stamp_ns`` = the newest consumed IMU stamp and
  ``count`` = samples consumed, at least every ``ACK_EVERY_SAMPLES`` samples, as soon as
  the last sample a clock step released is in, on a ``/clock`` that finds samples not yet
  acknowledged and on a re-sent ``/clock``; never an ack repeating the previous one
  otherwise.

Samples are navigated in batches (every ``ACK_EVERY_SAMPLES`` released samples and on
each clock step) through the compiled core (:class:`rins_ins.navigator.Navigator`);
pairing and fault handling are :class:`rins_ins.sync.StreamSync`'s, the message
contents :mod:`rins_ins.outputs`' (shared with the batch engine).

Fix covariance: the INS knows nothing of the simulator. Its ``/rins/ins/fix`` carries a
position covariance only when one is injected: a ``covariance_source`` (a function of
the stamp), or a ``covariance_model`` the node calls with the latched ``/rins/scenario``
YAML (and its own :class:`InsConfig`) to build one; the emulated unit's process,
:mod:`rins_tools.emulated_ins`, injects the analytic model's tracker that way. Without
either the fix covariance is ``COVARIANCE_TYPE_UNKNOWN`` (zeros), and so it stays when the
model gives no source for the scenario or refuses it (one warning).
"""
from __future__ import annotations

import sys
import time
from collections import deque
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PointStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import Imu, NavSatFix
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from rins_common import site as _site
from rins_common import topics
from rins_common.config import Key, Section, parse
from rins_common.errors import UserError
from rins_common.ros_params import (
    ACK_QOS,
    LATCHED_QOS,
    SAMPLE_QOS,
    TF_QOS,
    declare_section,
    reject_undeclared,
    run_node,
    use_sim_clock,
)
from rins_common.ros_tf import tf_message, transform_msg
from rins_common.rotation import IDENTITY, quat_from_rotvec, quat_rotate
from rins_common.units import DEG, NS
from rins_msgs.msg import Alignment, FlowAck, GimbalState, NavError

from . import outputs
from .config import SECTION, InsConfig
from .navigator import Navigator, NavSolution
from .strapdown import NavState
from .sync import StreamSync, TruthBuffer, TruthState

NODE_NAME = "ins"
#: Ready-ack period on the steady clock [s].
READY_ACK_PERIOD_S = 0.2
#: Wall-clock period of the check for released samples not yet navigated [s].
FLUSH_PERIOD_S = 0.02
#: Wall-clock silence of every input after which waiting samples are released [s].
WALL_TIMEOUT_S = 1.0
#: Diagnostics period in simulated time [ns].
DIAGNOSTICS_PERIOD_NS = NS


#: A covariance source: ``f(t_ns) -> (cov_enu_m2 (3, 3), COVARIANCE_TYPE_*)`` or None.
CovarianceSource = Callable[[int], "tuple[np.ndarray, int] | None"]
#: A covariance model: ``f(scenario_yaml, ins_config) -> CovarianceSource`` or None (no
#: stochastic term); raises UserError or ValueError for a scenario it cannot use.
CovarianceModel = Callable[[str, InsConfig], "CovarianceSource | None"]

#: The INS's initial state (node parameters, not scenario keys; unset: the site at rest).
INITIAL_SECTION = Section("initial", (
    Key("latitude_rad", None, "initial geodetic latitude (WGS-84) [rad]",
        lo=-90.0 * DEG, hi=90.0 * DEG),
    Key("longitude_rad", None, "initial longitude [rad]", lo=-360.0 * DEG, hi=360.0 * DEG),
    Key("height_m", None, "initial height above the WGS-84 ellipsoid [m]", lo=-1e4, hi=1e5),
    Key("velocity_enu_m_s", None, "initial velocity over the Earth (E, N, U) [m/s]",
        kind="vec3", lo=-1e4, hi=1e4),
    Key("attitude_rotvec_rad", None, "initial vehicle attitude base_link -> ENU as a rotation "
        "vector [rad]", kind="vec3", lo=-10.0, hi=10.0),
), doc="The INS's initial state (default: the site at rest, level, heading east).")

#: The gimbal's attitude at t = 0 (a node parameter; unset: gimbal zero). Servo settling
#: errors start the joints off zero (rins_kinematics.servo.start_rotation); the orchestrator
#: passes it, as the batch engine gives its navigator (``BatchEngine.gimbal0``).
GIMBAL0_SECTION = Section("initial_gimbal", (
    Key("rotvec_rad", None, "rot_vehicle_imu at t = 0 as a rotation vector [rad]", kind="vec3",
        lo=-10.0, hi=10.0),
), doc="Where the gimbal starts (default: zero).")

#: The node's own initial-state parameters (sections named as their prefixes).
_INITIAL = (INITIAL_SECTION, GIMBAL0_SECTION)

#: Every parameter of the node (``ins.*`` without prefix, ``site.*``, ``initial.*``,
#: ``initial_gimbal.*``).
PARAMETERS = Section("", SECTION.items + (_site.SECTION, INITIAL_SECTION, GIMBAL0_SECTION))


def initial_state(values: Mapping[str, Any], prefix: str = "initial") -> NavState | None:
    """The :class:`NavState` at t = 0 from the ``initial.*`` values; None when unset.

    Raises
    ------
    UserError
        Some but not all of the keys set, or a value out of range.
    """
    v = parse(INITIAL_SECTION, values, prefix)
    unset = [k for k, x in v.items() if x is None]
    if len(unset) == len(v):
        return None
    if unset:
        raise UserError(f"{prefix}.{unset[0]}: unset while {prefix}.* is partly given; "
                        f"allowed: all of {', '.join(v)} or none")
    return NavState(t_ns=0, lat_rad=v["latitude_rad"], lon_rad=v["longitude_rad"],
                    height_m=v["height_m"], vel_n=np.array(v["velocity_enu_m_s"]),
                    rot_n_b=quat_from_rotvec(np.array(v["attitude_rotvec_rad"])))


def initial_gimbal(values: Mapping[str, Any], prefix: str = "initial_gimbal") -> np.ndarray:
    """``rot_vehicle_imu`` (4,) at t = 0 from the ``initial_gimbal.*`` values (gimbal zero,
    :data:`IDENTITY`, when unset)."""
    v = parse(GIMBAL0_SECTION, values, prefix)["rotvec_rad"]
    return IDENTITY if v is None else quat_from_rotvec(np.array(v))


def _stamp_ns(header) -> int:
    return header.stamp.sec * NS + header.stamp.nanosec


def fill(msg: Any, fields: Mapping[str, Any]) -> Any:
    """Set the fields of a ROS message from a nested dict of :mod:`rins_ins.outputs`."""
    for key, value in fields.items():
        if type(value) is dict:     # the outputs module's plain dicts (an ABC check costs)
            fill(getattr(msg, key), value)
        else:
            setattr(msg, key, value)
    return msg


class InsNode(Node):
    """The strapdown INS of the rotational IMU (see the module docstring).

    Parameters
    ----------
    covariance_source : CovarianceSource, optional
        ENU position covariance of the solution at a stamp.
    covariance_model : CovarianceModel, optional
        Used when no ``covariance_source`` is given: called with the latched
        ``/rins/scenario`` YAML and the node's :class:`InsConfig` when it arrives, its
        source used from then on. Without either the fix covariance is
        ``COVARIANCE_TYPE_UNKNOWN``.
    **kwargs
        For :class:`rclpy.node.Node` (``context``, ``parameter_overrides``, ...).

    Raises
    ------
    UserError, rclpy.exceptions.ParameterException
        On a bad parameter (after destroying itself); :func:`main` turns either into
        one log line and exit status 2.
    """

    def __init__(self, covariance_source: CovarianceSource | None = None,
                 covariance_model: CovarianceModel | None = None, **kwargs) -> None:
        super().__init__(NODE_NAME, **kwargs)
        try:
            self._configure(covariance_source, covariance_model)
        except BaseException:
            self.destroy_node()
            raise

    def _configure(self, covariance_source: CovarianceSource | None,
                   covariance_model: CovarianceModel | None) -> None:
        values = declare_section(self, SECTION)
        site_values = declare_section(self, _site.SECTION, prefix="site")
        initial_values, gimbal_values = (declare_section(self, x, prefix=x.name) for x in _INITIAL)
        reject_undeclared(self)
        self.config = InsConfig.from_dict(values, prefix="")
        self.site = _site.Site.from_dict(site_values, prefix="site")
        self.vehicle0 = initial_state(initial_values)
        self.covariance_source = covariance_source
        self._covariance_model = covariance_model
        if covariance_source is None and covariance_model is not None:
            # The model takes the sensor specification in the scenario (its 1-sigma keys
            # and noise), never the drawn constants: an INS knows the distribution of its
            # sensor errors, not their values.
            self.create_subscription(String, topics.SCENARIO, self._on_scenario, LATCHED_QOS)
        self.sync = StreamSync(self.config)
        self.truth = TruthBuffer(self.config)
        self.nav = Navigator(self.site, self.config, 0, initial_gimbal(gimbal_values), self.vehicle0)
        self._warm_up()
        self._consumed = 0            # IMU samples consumed (navigated or restart marks)
        self._acked = -1
        self._clock_ns = -1           # newest /clock seen
        self._acked_ns = 0
        self._ack_lag_ns = int(topics.FLOW_WINDOW_S * NS) // 4
        self._status = 0              # flags of the samples since the last output
        self._waiting: deque[tuple] = deque()   # outputs waiting for their truth
        self._next_diag_ns = 0
        self._last_input = time.monotonic()
        self._last_out_ns = 0
        self._fix_pub = self.create_publisher(NavSatFix, topics.INS_FIX, SAMPLE_QOS)
        self._odom_pub = self.create_publisher(Odometry, topics.INS_ODOM, SAMPLE_QOS)
        self._imu_pub = self.create_publisher(Imu, topics.INS_IMU, SAMPLE_QOS)
        self._err_pub = self.create_publisher(NavError, topics.INS_ERROR, SAMPLE_QOS)
        # the self-alignment's result, once, latched; sent when the truth at its end is in
        self._align_pub = self.create_publisher(Alignment, topics.INS_ALIGNMENT, LATCHED_QOS)
        self._alignment_t_ns: int | None = None     # an alignment waiting for its truth
        self._alignment_sent = False
        self._diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, SAMPLE_QOS)
        self._tf_pub = self.create_publisher(TFMessage, topics.TF, TF_QOS)
        # /tf of the estimate at most at ins.tf_rate_hz: on the first output of each period
        self._tf_period_ns = (int(round(NS / self.config.tf_rate_hz))
                              if self.config.tf_rate_hz > 0 else 0)
        self._next_tf_ns = 0
        self._ack_pub = self.create_publisher(FlowAck, topics.FLOW_ACK, ACK_QOS)
        self._input_subs = (
            self.create_subscription(Imu, topics.IMU_RAW, self._on_imu, SAMPLE_QOS),
            self.create_subscription(GimbalState, topics.GIMBAL_STATE, self._on_gimbal,
                                     SAMPLE_QOS))
        self.create_subscription(NavSatFix, topics.TRUTH_FIX, self._on_truth_fix, SAMPLE_QOS)
        self.create_subscription(Odometry, topics.TRUTH_ODOM, self._on_truth_odom, SAMPLE_QOS)
        self._init_height_reference()
        use_sim_clock(self, self._on_clock)
        self._wall = Clock(clock_type=ClockType.SYSTEM_TIME)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._ready_timer = self.create_timer(READY_ACK_PERIOD_S, self._ready_ack, clock=steady)
        # the tail of a clock step (fewer than ACK_EVERY_SAMPLES samples, arriving after
        # the clock message) is navigated and acknowledged when the input goes quiet
        self._flush_timer = self.create_timer(FLUSH_PERIOD_S, self._flush, clock=steady)
        self._log_start()

    def _init_height_reference(self) -> None:
        """The external height stream (``height_reference: external``): readings by stamp,
        and the IMU samples waiting for theirs."""
        self._external_height = self.config.external_height
        self._heights: dict[int, float] = {}
        self._parked: deque[tuple] = deque()
        if self._external_height:       # an input: matched before this side is ready
            self._input_subs += (self.create_subscription(
                PointStamped, topics.HEIGHT_REFERENCE, self._on_height, SAMPLE_QOS),)

    def _log_start(self) -> None:
        start = "at rest at the site" if self.vehicle0 is None else (
            f"from {self.vehicle0.lat_rad / DEG:.6f} deg, {self.vehicle0.lon_rad / DEG:.6f} deg, "
            f"{float(np.hypot(*self.vehicle0.vel_n[:2])):.3f} m/s")
        self.get_logger().info(
            f"nav_frame {self.config.nav_frame}, mechanization {self.config.mechanization}, "
            f"vertical {self.config.vertical}, outputs at {self.config.output_rate_hz:g} Hz; "
            f"site {self.site.latitude_deg:g} deg, {self.site.longitude_deg:g} deg, "
            f"{self.site.height_m:g} m; starts {start}")

    def _warm_up(self) -> None:
        """Navigate two samples on a throwaway navigator before the first ready ack.

        numba loads a kernel from its disk cache (or compiles it) on the first call: 0.3 s
        here, which would stall the first outputs of a paced run; the orchestrator starts
        the clock only after the ready acks, so this costs no simulated time.
        """
        period_ns = int(round(NS / self.config.output_rate_hz))
        t_ns = np.array([0, period_ns // 2, period_ns], dtype=np.int64)
        Navigator(self.site, self.config).update(t_ns, np.zeros((2, 3)), np.zeros((2, 3)),
                                                 np.tile(IDENTITY, (2, 1)))

    @property
    def consumed(self) -> int:
        """IMU samples consumed so far."""
        return self._consumed

    @property
    def counters(self) -> outputs.Counters:
        return self.sync.counters

    # -- inputs ---------------------------------------------------------------------------
    def _on_imu(self, msg: Imu) -> None:
        self._last_input = time.monotonic()
        w, a = msg.angular_velocity, msg.linear_acceleration
        sample = (_stamp_ns(msg.header), (w.x, w.y, w.z), (a.x, a.y, a.z))
        if self._external_height and (self._parked or sample[0] not in self._heights):
            self._parked.append(sample)     # waits for the height reading of its stamp
            return
        self.sync.add_imu(*sample)
        self._maybe_process()

    def _on_height(self, msg: PointStamped) -> None:
        self._last_input = time.monotonic()
        self._heights[_stamp_ns(msg.header)] = msg.point.z
        self._release_parked()

    def _release_parked(self, everything: bool = False) -> None:
        """IMU samples whose height reading is in (all of them with ``everything``), in
        order, into the synchroniser."""
        released = False
        while self._parked and (everything or self._parked[0][0] in self._heights):
            self.sync.add_imu(*self._parked.popleft())
            released = True
        if released:
            self._maybe_process()

    def _height_readings(self, t_ns: np.ndarray) -> np.ndarray | None:
        """The readings at the sample stamps ``t_ns`` (NaN where none came); None without
        the external reference."""
        if not self._external_height:
            return None
        out = np.array([self._heights.pop(t, np.nan) for t in t_ns.tolist()])
        if len(self._heights) > self.config.sync_buffer_samples:   # readings never used
            last = int(t_ns[-1])
            self._heights = {t: z for t, z in self._heights.items() if t > last}
        return out

    def _on_gimbal(self, msg: GimbalState) -> None:
        self._last_input = time.monotonic()
        o, w = msg.orientation, msg.omega_vb_imu
        self.sync.add_gimbal(_stamp_ns(msg.header), (o.x, o.y, o.z, o.w), (w.x, w.y, w.z))
        self._maybe_process()

    def _on_truth_fix(self, msg: NavSatFix) -> None:
        self._last_input = time.monotonic()
        self.truth.add_fix(_stamp_ns(msg.header), msg.latitude * DEG, msg.longitude * DEG,
                           msg.altitude)
        self._resolve_truth()

    def _on_truth_odom(self, msg: Odometry) -> None:
        self._last_input = time.monotonic()
        o, v = msg.pose.pose.orientation, msg.twist.twist.linear
        q = np.array([o.x, o.y, o.z, o.w])
        # REP-105: the twist is in the child frame (base_link); truth errors are in ENU
        vel_n = quat_rotate(q, np.array([v.x, v.y, v.z])) if np.any(q) else np.full(3, np.nan)
        self.truth.add_odom(_stamp_ns(msg.header), q, vel_n)
        self._resolve_truth()

    def _on_clock(self, msg: ClockMsg) -> None:
        now = msg.clock.sec * NS + msg.clock.nanosec
        # the same clock again is the orchestrator re-sending it because it misses an
        # ack: answer even if this side has nothing new
        repeat = now == self._clock_ns
        self._clock_ns = now
        self.sync.advance(now)
        self._process()
        self._ack(force=repeat)

    # -- flow control ---------------------------------------------------------------------
    def _ready_ack(self) -> None:
        if self._consumed:
            self._ready_timer.cancel()
            return
        # ready only once this side has matched the IMU and gimbal publishers too: a
        # publisher may see the match before the subscriber does, and what it sends in
        # between is lost (volatile durability)
        # count: the subscriptions matched on every output (the orchestrator waits for
        # its recorder to be among them before starting the clock)
        if all(sub.get_publisher_count() > 0 for sub in self._input_subs):
            self._send_ack(-1, min(pub.get_subscription_count() for pub in (
                self._fix_pub, self._odom_pub, self._imu_pub, self._err_pub)))

    def _send_ack(self, stamp_ns: int, count: int) -> None:
        ack = FlowAck()
        ack.header.stamp = self._wall.now().to_msg()
        ack.node = self.get_name()
        ack.stamp_ns = int(stamp_ns)
        ack.count = int(count)
        self._ack_pub.publish(ack)

    def _ack(self, force: bool = False) -> None:
        # an ack that says nothing new is not sent (unless asked for): every message costs
        # each process it wakes about 0.25 ms of CPU here (a clock step without new
        # samples, or the clock arriving after the step's samples were acknowledged)
        if not force and (self._consumed, self.sync.newest_released_ns) == (
                self._acked, self._acked_ns):
            return
        self._send_ack(self.sync.newest_released_ns, self._consumed)
        self._acked = self._consumed
        self._acked_ns = self.sync.newest_released_ns

    def _flush(self) -> None:
        idle = time.monotonic() - self._last_input > WALL_TIMEOUT_S
        if idle and self._parked:
            self._release_parked(everything=True)   # the readings will not come
        if idle and (self.sync.pending or self._waiting):
            # nothing has arrived for a while: the partners will not come (end of a run
            # with a dead producer); release what waits rather than hold the graph
            self.sync.flush()
            self._process()
            self._resolve_truth(final=True)
            self._ack()
        elif self.sync.counters.imu_samples > self._consumed:
            self._process()
            self._ack()

    def _maybe_process(self) -> None:
        # at least every ACK_EVERY_SAMPLES samples, never more than a quarter of the
        # flow window behind (at low IMU rates ten samples are longer than the window),
        # and at once when the clock step's last sample is in (the next one would lie
        # beyond the clock: the orchestrator is waiting for exactly this ack)
        waiting = self.sync.counters.imu_samples - self._consumed
        if not waiting:
            return
        newest = self.sync.newest_released_ns
        due = waiting >= topics.ACK_EVERY_SAMPLES
        late = newest - self._acked_ns >= self._ack_lag_ns
        now, period = self.sync.now_ns, self.sync.period_ns
        caught_up = now is not None and period is not None and newest + period > now
        if due or late or caught_up:
            self._process()
            self._ack()

    # -- navigation -----------------------------------------------------------------------
    def _process(self) -> None:
        for seg in self.sync.take():
            if seg.reset:
                self._resolve_alignment(final=True)   # the old epoch's, if it is waiting
                self._alignment_sent = False          # a new epoch aligns again
                self.nav.reset(int(seg.t_ns[0]), seg.rot_vehicle_imu0)
                self._consumed += 1
                self._resolve_truth(final=True)   # the old epoch's outputs: now or never
                self.truth.restart()
                self._next_diag_ns = 0                # diagnostics go on in the new epoch
                self._last_out_ns = int(seg.t_ns[0])  # prune truth of the new epoch only
            if len(seg) == 0:
                continue
            sol = self.nav.update(seg.t_ns, seg.dtheta_b, seg.dv_b, seg.rot_vehicle_imu,
                                  self._height_readings(seg.t_ns[1:]))
            self._publish(sol, seg.status)
            if self.nav.alignment is not None and not self._alignment_sent:
                self._alignment_t_ns = int(self.nav.alignment.t_ns)
            self._status |= int(np.bitwise_or.reduce(seg.status[_after(sol, len(seg)):],
                                                     initial=0))
            self._consumed += len(seg)
        self.truth.advance(self.sync.newest_released_ns)
        self._resolve_truth()

    def _publish(self, sol: NavSolution, status: np.ndarray) -> None:
        if len(sol) == 0:
            return
        events = self.sync.take_events()
        pos_enu = w_nv = None
        start = 0
        for m in range(len(sol)):
            t = int(sol.t_ns[m])
            k = int(sol.sample[m])
            st = self._status | events | int(np.bitwise_or.reduce(status[start:k + 1],
                                                                  initial=0))
            self._status = 0
            events = 0
            start = k + 1
            cov = self.covariance_source(t) if self.covariance_source is not None else None
            fix = outputs.fix_fields(t, sol.lat_rad[m], sol.lon_rad[m], sol.height_m[m],
                                     *(cov if cov is not None else ()))
            self._fix_pub.publish(fill(NavSatFix(), fix))
            if pos_enu is None:     # after the first fix: it is what latency is measured on
                pos_enu = outputs.local_enu_m(sol.lat_rad, sol.lon_rad, sol.height_m,
                                              self.site.lat_rad, self.site.lon_rad,
                                              self.site.height_m)
                w_nv = outputs.omega_nv_v(sol.lat_rad, sol.height_m, sol.vel_n,
                                          sol.rot_n_vehicle, sol.omega_iv_v)
                pos_map, rot_map = self.site.pose_in_map(sol.lat_rad, sol.lon_rad,
                                                         sol.height_m, sol.rot_n_vehicle)
            self._odom_pub.publish(fill(Odometry(), outputs.odom_fields(
                t, pos_enu[m], sol.vel_n[m], sol.rot_n_vehicle[m], w_nv[m])))
            self._imu_pub.publish(fill(Imu(), outputs.imu_fields(
                t, sol.rot_n_vehicle[m], sol.omega_iv_v[m], sol.f_v[m])))
            if self._tf_period_ns and t >= self._next_tf_ns:
                self._next_tf_ns = t - t % self._tf_period_ns + self._tf_period_ns
                sec, nsec = divmod(t, NS)
                self._tf_pub.publish(tf_message(transform_msg(
                    sec, nsec, topics.FRAME_MAP, topics.FRAME_INS_VEHICLE, rot_map[m], pos_map[m])))
            self._waiting.append((t, sol.lat_rad[m], sol.lon_rad[m], sol.height_m[m],
                                  sol.vel_n[m].copy(), sol.rot_n_vehicle[m].copy(), st,
                                  self._consumed + k + 1))
            self._last_out_ns = t
        # flags of events not tied to a sample wait for the next output
        self._status |= events

    def _resolve_truth(self, final: bool = False) -> None:
        """Publish the NavError of the outputs whose truth is known (or known missing)."""
        while self._waiting:
            t, lat, lon, h, vel, q, st, n_imu = self._waiting[0]
            truth = self.truth.find(t)
            if truth.state is TruthState.WAIT and not final:
                break
            self._waiting.popleft()
            if truth.sample is None:     # missing (or, with final, never to come)
                errors: Mapping[str, Any] = outputs.NAN_ERRORS
                st |= outputs.STATUS_NO_TRUTH
                self.sync.counters.no_truth += 1
            else:
                e = outputs.nav_errors(np.array([lat]), np.array([lon]), np.array([h]),
                                       vel[None, :], q[None, :], truth.sample)
                errors = {k: v[0] for k, v in e.items()}
            counters = outputs.Counters(**self.sync.counters.as_dict())
            counters.imu_samples = n_imu
            msg = fill(NavError(), outputs.nav_error_fields(t, errors, st, counters))
            self._err_pub.publish(msg)
            if t >= self._next_diag_ns:
                self._publish_diagnostics(t, st)
                self._next_diag_ns = (t // DIAGNOSTICS_PERIOD_NS + 1) * DIAGNOSTICS_PERIOD_NS
        self._resolve_alignment(final)
        keep = self._waiting[0][0] if self._waiting else self._last_out_ns
        if self._alignment_t_ns is not None:
            keep = min(keep, self._alignment_t_ns)
        self.truth.prune(keep)

    def _resolve_alignment(self, final: bool) -> None:
        """Publish ``/rins/ins/alignment`` once the truth at the alignment's end is known
        (with NaN errors if it never comes)."""
        if self._alignment_t_ns is None:
            return
        truth = self.truth.find(self._alignment_t_ns)
        if truth.state is TruthState.WAIT and not final:
            return
        q_true = None if truth.sample is None else truth.sample.rot_n_vehicle
        report = self.nav.alignment_report(q_true)
        if report is not None:
            self._align_pub.publish(fill(Alignment(), outputs.alignment_fields(report)))
        self._alignment_t_ns = None
        self._alignment_sent = True

    def _publish_diagnostics(self, t: int, status: int) -> None:
        d = outputs.diagnostic_fields(t, f"{self.get_name()}: navigation", self.sync.counters,
                                      status, {"pending_imu": self.sync.pending,
                                               "nav_frame": self.config.nav_frame})
        arr = DiagnosticArray()
        fill(arr.header, d["header"])
        for s in d["status"]:
            ds = DiagnosticStatus(level=bytes([s["level"]]), name=s["name"],
                                  message=s["message"], hardware_id=s["hardware_id"])
            ds.values = [KeyValue(key=v["key"], value=v["value"]) for v in s["values"]]
            arr.status.append(ds)
        self._diag_pub.publish(arr)

    def _on_scenario(self, msg: String) -> None:
        """Build the covariance source with the injected model from ``/rins/scenario``."""
        if self.covariance_source is not None or self._covariance_model is None:
            return
        try:
            source = self._covariance_model(msg.data, self.config)
        except (UserError, ValueError, TypeError, AttributeError) as exc:
            self.get_logger().warning(f"/rins/scenario gives no fix covariance: {exc}")
            return
        if source is not None:
            self.covariance_source = source
            self.get_logger().info("fix covariance from the scenario's sensor specification")


def _after(sol: NavSolution, n: int) -> int:
    """Index of the first sample after the last output of a chunk."""
    return int(sol.sample[-1]) + 1 if len(sol) else 0


def main(args: list[str] | None = None) -> int:
    """Run the node until shutdown; 2 on a bad parameter (one log line, no traceback).

    No covariance model is injected: the fix covariance is ``COVARIANCE_TYPE_UNKNOWN``
    (the emulated unit's INS, with the analytic model's, is
    :func:`rins_tools.emulated_ins.main`)."""
    return run_node(InsNode, NODE_NAME, PARAMETERS, args)


if __name__ == "__main__":
    sys.exit(main())
