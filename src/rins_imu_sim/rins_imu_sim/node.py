"""The IMU node: the virtual RLG/accelerometer IMU in simulated time (a thin layer).

Parameters (read-only, declared with descriptors and ranges from the config sections):

* the ``imu.*`` keys without their prefix: ``rate_hz``, ``seed``, ``gyro.bias_deg_h``,
  ``gyro.misalignment_arcsec.xz``, ``accel.vrw_ug_rthz``, ``temperature.ambient_degc``, ...
  (:data:`rins_imu_sim.config.SECTION`);
* ``site.*`` (:data:`rins_common.site.SECTION`) and ``turntable.*``
  (:data:`rins_turntable.config.SECTION`): the node builds the same schedule as the
  turntable node from the same keys, so the motion has one definition;
* ``vehicle.*`` (:data:`rins_kinematics.vehicle.SECTION`): the vehicle the gimbal sits on.
  ``static`` (the default) keeps the closed-form truth of the test stand
  (:func:`rins_kinematics.size_effect.size_effect_truth`: ``truth_for`` unless
  ``accel.position_*_m`` is set, :func:`~rins_kinematics.truth.truth_state`);
  ``moored`` and ``transit`` take the IMU truth from
  :class:`~rins_kinematics.truth.VehicleTruth` and the truth topics from
  :func:`~rins_kinematics.truth.vehicle_truth_state`, the functions the batch engine
  uses (docs/vehicle.md);
* ``output_rate_hz``: rate of the truth and temperature topics (default 1 Hz);
* ``height_reference``, ``height_reference_noise_m`` (:data:`HEIGHT_SECTION`, the INS's
  ``ins.*`` keys of the same names, passed by the orchestrator): with ``external`` the node
  also simulates the INS's external height sensor (:mod:`rins_imu_sim.height_reference`).

A bad value, or a parameter the node does not declare (``imu.rate_hz`` for ``rate_hz``):
one error line, exit status 2.

Topics (QoS from :mod:`rins_common.topics`):

* subscribes ``/clock`` (RELIABLE, KEEP_LAST 5000);
* ``/rins/imu/data_raw`` (sensor_msgs/Imu, frame ``rins_imu``) at ``rate_hz``, stamped
  at the interval ends ``t_k = round(k * 1e9 / rate_hz)``, k >= 1:
  ``angular_velocity = dtheta_k / dt_k`` and ``linear_acceleration = dv_k / dt_k``, the
  interval means of the *measured* increments (``dt_k = t_k - t_{k-1}``, so a consumer
  multiplying by the difference of consecutive stamps gets the increments back to the
  last bit of a float64 quotient); ``orientation_covariance[0] = -1`` (no orientation,
  REP-145); angular velocity covariance ``diag(ARW^2 / dt)`` [rad^2/s^2], linear
  acceleration covariance ``diag(VRW^2 / dt)`` [m^2/s^4] (the white noise of one sample);
* ``/rins/truth/fix`` (sensor_msgs/NavSatFix, frame ``base_link``: the vehicle's
  position, WGS-84 ellipsoid height, exact so covariance 0 of type KNOWN) and
  ``/rins/truth/odom`` (nav_msgs/Odometry, frame ``map`` (ENU) with its origin at the site,
  child ``base_link``, in the convention of ``/rins/ins/odom`` (rins_ins.outputs) so the two
  compare directly: position the (east, north, up) offset from the site
  (:func:`rins_common.earth.position_error_m`), attitude ``rot_n_vehicle`` (base_link ->
  local ENU), twist in base_link (REP-105): linear ``rot_vehicle_n v_n``, angular
  ``omega_nv_v``; all zero but the attitude for the static vehicle) at ``output_rate_hz``,
  stamped ``t_j = round(j * 1e9 / output_rate_hz)``, j >= 1;
* ``/rins/imu/temperature`` (sensor_msgs/Temperature [degC], frame ``rins_imu``) at
  ``output_rate_hz``: the IMU block temperature of the model at ``t_j``;
* ``/rins/imu/error_model`` (rins_msgs/ImuErrorModel, RELIABLE, TRANSIENT_LOCAL, depth 1):
  the values in effect (random constants drawn), latched once at start;
* ``/tf`` (tf2_msgs/TFMessage): the true vehicle pose ``map -> base_link`` at the truth
  output stamps (``map``: ENU fixed at the site), and, latched on ``/tf_static``, the site
  in the Earth-fixed frame ``earth -> map`` (ECEF, REP-105);
* ``/rins/aiding/height`` (geometry_msgs/PointStamped, frame ``base_link``; only with
  ``height_reference: external``): one reading per IMU sample, stamped as the sample and
  published just before it, ``point.z`` = true height plus the white noise (the readings
  the batch engine gives its navigator: same generator, same stamps);
* ``/rins/flow/ack`` (rins_msgs/FlowAck): ready acks until the first ``/clock``.

Flow control (producer side, :mod:`rins_common.topics`): nothing before the first
``/clock``; then, on each clock message, every sample with a stamp <= clock not yet
published, in order, generated in one vectorised truth + model call per chunk of at most
:data:`CHUNK_SAMPLES`.
"""
from __future__ import annotations

import copy
import sys

import numpy as np
from geometry_msgs.msg import PointStamped, Quaternion
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import Imu, NavSatFix, NavSatStatus, Temperature
from tf2_msgs.msg import TFMessage

from rins_common import earth, topics
from rins_common import site as _site
from rins_common.config import Key, Section, parse
from rins_common.ros_params import (
    ACK_QOS,
    LATCHED_QOS,
    SAMPLE_QOS,
    TF_QOS,
    TF_STATIC_QOS,
    declare_section,
    reject_undeclared,
    run_node,
    use_sim_clock,
)
from rins_common.ros_tf import tf_message, transform_msg
from rins_common.rotation import quat_conj, quat_rotate
from rins_common.timing import sample_index, sample_times_ns
from rins_common.units import DEG, NS
from rins_kinematics import vehicle as _vehicle
from rins_kinematics.size_effect import size_effect_truth
from rins_kinematics.truth import TruthState, truth_state, vehicle_truth_state
from rins_msgs.msg import FlowAck, ImuErrorModel
from rins_turntable import config as _turntable

from .config import SECTION, ImuConfig
from .height_reference import HeightReference
from .model import ImuModel, temperature_degc

NODE_NAME = "imu_sim"

#: The node's own key besides imu.*, site.* and turntable.*.
OUTPUT_SECTION = Section("", (
    Key("output_rate_hz", 1.0, "rate of /rins/truth/fix, /rins/truth/odom and "
        "/rins/imu/temperature [Hz]", lo=0.0, lo_open=True, hi=2000.0),
))

#: The INS's external height sensor, simulated here (the ``ins.*`` keys of the same names).
HEIGHT_SECTION = Section("", (
    Key("height_reference", "site", "site (no height stream) or external (publish "
        f"{topics.HEIGHT_REFERENCE}: one reading per IMU sample, true height plus white noise)",
        kind="choice", choices=("site", "external")),
    Key("height_reference_noise_m", 0.05, "1-sigma white noise of each height reading [m]",
        lo=0.0, hi=100.0),
))

#: Samples computed per vectorised call (bounds memory when the clock jumps far ahead).
CHUNK_SAMPLES = 20_000
#: Ready-ack period on the steady clock [s].
READY_ACK_PERIOD_S = 0.2



class ImuSimNode(Node):
    """Publishes the measured IMU increments at every sample time the clock releases.

    Keyword arguments go to :class:`rclpy.node.Node` (``context``,
    ``parameter_overrides``, ...). Raises :class:`UserError` or
    :class:`rclpy.exceptions.ParameterException` on a bad parameter (after destroying
    itself); :func:`main` turns either into one log line and exit status 2.
    """

    def __init__(self, **kwargs) -> None:
        super().__init__(NODE_NAME, **kwargs)
        try:
            self._configure()
        except BaseException:
            self.destroy_node()
            raise

    def _configure(self) -> None:
        imu_values = declare_section(self, SECTION)
        site_values = declare_section(self, _site.SECTION, prefix="site")
        tt_values = declare_section(self, _turntable.SECTION, prefix="turntable")
        vehicle_values = declare_section(self, _vehicle.SECTION, prefix="vehicle")
        out_rate = declare_section(self, OUTPUT_SECTION)["output_rate_hz"]
        height_values = parse(HEIGHT_SECTION, declare_section(self, HEIGHT_SECTION))
        reject_undeclared(self)     # a misspelt or prefixed key is an error, not a default
        self.output_rate_hz = OUTPUT_SECTION.items[0].validate(out_rate, "output_rate_hz")
        # parameter names are the keys without "imu.": so are the error messages
        self.config = ImuConfig.from_dict(imu_values, prefix="")
        self.site = _site.Site.from_dict(site_values, prefix="site")
        self.turntable = _turntable.TurntableConfig.from_dict(tt_values, prefix="turntable")
        self.schedule = self.turntable.schedule()
        self.joint_schedule = self.turntable.joint_schedule()  # what the joints follow (servo)
        # what the block really follows: that in the real gimbal geometry
        # (turntable.geometry.*, mounting_misalignment_arcsec; rins_kinematics.installation)
        self.block_schedule = self.turntable.block_schedule(
            self.config.mounting_misalignment_arcsec, self.joint_schedule)
        self.rate_hz = self.config.rate_hz
        self._set_truth(_vehicle.VehicleConfig.from_dict(vehicle_values, prefix="vehicle"))
        self.model = ImuModel(self.config)
        self.height_reference = None if height_values["height_reference"] != "external" else \
            HeightReference(height_values["height_reference_noise_m"], self.config.seed)

        self._next_k = 1            # next IMU sample number
        self._next_j = 1            # next output-rate sample number
        self._published = 0
        self._started = False
        self._imu_pub = self.create_publisher(Imu, topics.IMU_RAW, SAMPLE_QOS)
        self._height_pub = None if self.height_reference is None else \
            self.create_publisher(PointStamped, topics.HEIGHT_REFERENCE, SAMPLE_QOS)
        self._fix_pub = self.create_publisher(NavSatFix, topics.TRUTH_FIX, SAMPLE_QOS)
        self._odom_pub = self.create_publisher(Odometry, topics.TRUTH_ODOM, SAMPLE_QOS)
        self._temp_pub = self.create_publisher(Temperature, topics.IMU_TEMPERATURE, SAMPLE_QOS)
        self._model_pub = self.create_publisher(ImuErrorModel, topics.IMU_ERROR_MODEL,
                                                LATCHED_QOS)
        self._ack_pub = self.create_publisher(FlowAck, topics.FLOW_ACK, ACK_QOS)
        self._tf_pub = self.create_publisher(TFMessage, topics.TF, TF_QOS)
        self._tf_static_pub = self.create_publisher(TFMessage, topics.TF_STATIC, TF_STATIC_QOS)
        pos_e, rot_e = self.site.earth_to_map()
        self._tf_static_pub.publish(tf_message(
            transform_msg(0, 0, topics.FRAME_EARTH, topics.FRAME_MAP, rot_e, pos_e)))
        self._clock_sub = use_sim_clock(self, self._on_clock)
        self._wall = Clock(clock_type=ClockType.SYSTEM_TIME)
        self._ack_timer = self.create_timer(READY_ACK_PERIOD_S, self._ready_ack,
                                            clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._imu_msg = self._imu_template()
        self._model_pub.publish(self.error_model_msg())
        self._warm_up()
        g, a = self.config.gyro, self.config.accel
        vc = self.vehicle.config if self.vehicle is not None else None
        motion = "static" if vc is None else vc.motion + (
            f" {vc.speed_kn:g} kn, heading {vc.heading_deg:g} deg"
            if vc.motion == _vehicle.MOTION_TRANSIT else "")
        self.get_logger().info(
            f"IMU {self.rate_hz:g} Hz, seed {self.config.seed}; vehicle {motion}; "
            f"{self.schedule.summary()}; "
            f"gyro bias {list(g.bias_deg_h)} deg/h, ARW {g.arw_deg_rth:g} deg/rt-h; "
            f"accel bias {list(a.bias_ug)} ug, VRW {a.vrw_ug_rthz:g} ug/rt-Hz")

    def _set_truth(self, vehicle: _vehicle.VehicleConfig) -> None:
        """The IMU truth and the truth state of the static test stand or the moving vehicle
        (``self.vehicle`` None for the static one), as the batch engine builds them."""
        size = self.config.accel.size_effect_m      # imu.accel.position_*_m (size effect)
        if not vehicle.moving:
            self.vehicle = None
            self.truth = size_effect_truth(self.block_schedule, self.site,
                                           self.config.lever_arm_m, size)
            return
        self.vehicle = _vehicle.Vehicle(vehicle, self.site)
        self.truth = size_effect_truth(self.block_schedule, self.site, self.config.lever_arm_m,
                                       size, self.vehicle)

    def truth_state(self, t_ns: np.ndarray) -> TruthState:
        """The vehicle's true state at ``t_ns`` (what the truth topics and /tf carry)."""
        if self.vehicle is None:
            return truth_state(self.site, t_ns)
        return vehicle_truth_state(self.vehicle, t_ns)

    def _warm_up(self) -> None:
        """Run the compiled kernels once, on a copy of the model, before the first ready ack.

        numba loads a kernel from its disk cache (or compiles it) on the first call: 0.3 s
        here, which would stall the first samples of a paced run; the orchestrator starts
        the clock only after the ready acks, so this costs no simulated time. The interval
        spans a whole cycle so every kind of schedule piece is integrated once.
        """
        t_ns = np.array([0, max(self.schedule.cycle_ns, NS)], dtype=np.int64)
        dth, dv = self.truth.increments(t_ns)
        copy.deepcopy(self.model).measure(t_ns, dth, dv)

    @property
    def published(self) -> int:
        """IMU samples published so far."""
        return self._published

    # -- messages that do not change ------------------------------------------------------
    def error_model_msg(self) -> ImuErrorModel:
        """The latched error model: the values in effect (random constants drawn)."""
        msg = ImuErrorModel()
        msg.header.frame_id = topics.FRAME_IMU
        for name, value in self.model.error_model_fields().items():
            setattr(msg, name, value)
        return msg

    def _imu_template(self) -> Imu:
        msg = Imu()
        msg.header.frame_id = topics.FRAME_IMU
        msg.orientation = Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)
        msg.orientation_covariance[0] = -1.0          # no orientation estimate (REP-145)
        arw2, vrw2 = self.model.white_noise_psd()
        dt = 1.0 / self.rate_hz
        for i in (0, 4, 8):
            msg.angular_velocity_covariance[i] = arw2 / dt
            msg.linear_acceleration_covariance[i] = vrw2 / dt
        return msg

    # -- flow control ---------------------------------------------------------------------
    def _ready_ack(self) -> None:
        if self._started:
            return
        msg = FlowAck()
        msg.header.stamp = self._wall.now().to_msg()
        msg.node = self.get_name()
        msg.stamp_ns = -1
        msg.count = self._imu_pub.get_subscription_count()
        self._ack_pub.publish(msg)

    def _on_clock(self, msg: ClockMsg) -> None:
        clock_ns = msg.clock.sec * NS + msg.clock.nanosec
        if not self._started:
            self._started = True
            self._ack_timer.cancel()
        k_last = sample_index(self.rate_hz, clock_ns)
        while self._next_k <= k_last:   # a clock going backwards publishes nothing
            k1 = min(k_last + 1, self._next_k + CHUNK_SAMPLES)
            # boundaries t_{k-1} .. t_{k1-1}: samples next_k .. k1-1 with their starts
            t_ns = sample_times_ns(self.rate_hz, self._next_k - 1, k1)
            dth, dv = self.truth.increments(t_ns)
            dth_m, dv_m, _ = self.model.measure(t_ns, dth, dv, temperature=False)
            if self.height_reference is not None:
                self._publish_heights(t_ns[1:])
            self._publish_imu(t_ns, dth_m, dv_m)
            self._next_k = k1
        j_last = sample_index(self.output_rate_hz, clock_ns)
        if self._next_j <= j_last:
            t_out = sample_times_ns(self.output_rate_hz, self._next_j, j_last + 1)
            self._publish_outputs(t_out)
            self._next_j = j_last + 1

    # -- per-sample publication -----------------------------------------------------------
    def _publish_heights(self, t_ns: np.ndarray) -> None:
        """The external height readings at the sample stamps ``t_ns`` (N,), in stamp order:
        ``site.height_m`` plus the heave, as the batch engine's ``height_reading``."""
        h = self.site.height_m + (0.0 if self.vehicle is None else
                                  self.vehicle.heave_m(t_ns / NS))
        z = self.height_reference.measure(np.broadcast_to(h, t_ns.shape)).tolist()
        msg = PointStamped()
        msg.header.frame_id = topics.FRAME_VEHICLE
        sec, nsec = np.divmod(t_ns, NS)
        for s, ns, zi in zip(sec.tolist(), nsec.tolist(), z):
            msg.header.stamp.sec = s
            msg.header.stamp.nanosec = ns
            msg.point.z = zi
            self._height_pub.publish(msg)

    def _publish_imu(self, t_ns: np.ndarray, dth: np.ndarray, dv: np.ndarray) -> None:
        dt = np.diff(t_ns) / NS
        w = (dth / dt[:, None]).tolist()
        a = (dv / dt[:, None]).tolist()
        sec, nsec = np.divmod(t_ns[1:], NS)
        m = self._imu_msg
        st, av, la = m.header.stamp, m.angular_velocity, m.linear_acceleration
        for s, ns, wi, ai in zip(sec.tolist(), nsec.tolist(), w, a):
            st.sec = s
            st.nanosec = ns
            av.x, av.y, av.z = wi
            la.x, la.y, la.z = ai
            self._imu_pub.publish(m)
        self._published += len(w)

    def _publish_outputs(self, t_ns: np.ndarray) -> None:
        truth = self.truth_state(t_ns)
        n = len(t_ns)
        lat, lon, h = (np.broadcast_to(np.asarray(v, dtype=float), (n,))
                       for v in (truth.lat_rad, truth.lon_rad, truth.height_m))
        north, east, up = earth.position_error_m(lat, lon, h, self.site.lat_rad,
                                                 self.site.lon_rad, self.site.height_m)
        pos_enu = np.stack([east, north, up], axis=-1)
        vel_v = quat_rotate(quat_conj(truth.rot_n_vehicle), truth.vel_n)   # REP-105: base_link
        pos_map, rot_map = self.site.pose_in_map(lat, lon, h, truth.rot_n_vehicle)
        sec, nsec = np.divmod(t_ns, NS)
        for s, ns, p_m, q_m in zip(sec.tolist(), nsec.tolist(), pos_map.tolist(),
                                   rot_map.tolist()):
            self._tf_pub.publish(tf_message(
                transform_msg(s, ns, topics.FRAME_MAP, topics.FRAME_VEHICLE, q_m, p_m)))
        fix, odom, temp = self._output_templates()
        temps = temperature_degc(self.config.temperature, t_ns).tolist()
        for s, ns, la, lo, hi, p, q, v, w, tc in zip(
                sec.tolist(), nsec.tolist(), (lat / DEG).tolist(), (lon / DEG).tolist(),
                h.tolist(), pos_enu.tolist(), truth.rot_n_vehicle.tolist(), vel_v.tolist(),
                truth.omega_nv_v.tolist(), temps):
            for msg in (fix, odom, temp):
                msg.header.stamp.sec = s
                msg.header.stamp.nanosec = ns
            fix.latitude, fix.longitude, fix.altitude = la, lo, hi
            pose = odom.pose.pose
            pose.position.x, pose.position.y, pose.position.z = p
            pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w = q
            lin, ang = odom.twist.twist.linear, odom.twist.twist.angular
            lin.x, lin.y, lin.z = v
            ang.x, ang.y, ang.z = w
            temp.temperature = tc
            self._fix_pub.publish(fix)
            self._odom_pub.publish(odom)
            self._temp_pub.publish(temp)

    @staticmethod
    def _output_templates() -> tuple[NavSatFix, Odometry, Temperature]:
        fix = NavSatFix()
        fix.header.frame_id = topics.FRAME_VEHICLE
        fix.status.status = NavSatStatus.STATUS_FIX
        fix.status.service = NavSatStatus.SERVICE_GPS
        fix.position_covariance_type = NavSatFix.COVARIANCE_TYPE_KNOWN   # exact: zero
        odom = Odometry()
        odom.header.frame_id = topics.FRAME_NAV
        odom.child_frame_id = topics.FRAME_VEHICLE
        temp = Temperature()
        temp.header.frame_id = topics.FRAME_IMU
        return fix, odom, temp


def main(args: list[str] | None = None) -> int:
    """Run the node until shutdown; 2 on a bad parameter (one log line, no traceback)."""
    items = SECTION.items + (_site.SECTION, _turntable.SECTION, _vehicle.SECTION) \
        + OUTPUT_SECTION.items + HEIGHT_SECTION.items
    return run_node(ImuSimNode, NODE_NAME, Section("", items), args)


if __name__ == "__main__":
    sys.exit(main())
