"""The IMU node: the virtual RLG/accelerometer IMU in simulated time (a thin layer).

Parameters (read-only, declared with descriptors and ranges from the config sections):

* the ``imu.*`` keys without their prefix: ``rate_hz``, ``seed``, ``gyro.bias_deg_h``,
  ``gyro.misalignment_arcsec.xz``, ``accel.vrw_ug_rthz``, ``temperature.ambient_degc``, ...
  (:data:`rins_imu_sim.config.SECTION`);
* ``site.*`` (:data:`rins_common.site.SECTION`) and ``turntable.*``
  (:data:`rins_turntable.config.SECTION`): the node builds the same schedule as the
  turntable node from the same keys, so the motion has one definition;
* ``output_rate_hz``: rate of the truth and temperature topics (default 1 Hz).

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
* ``/rins/truth/fix`` (sensor_msgs/NavSatFix, frame ``base_link``: the site, WGS-84
  ellipsoid height, exact so covariance 0 of type KNOWN) and ``/rins/truth/odom``
  (nav_msgs/Odometry, frame ``map`` (ENU) with its origin at the site, child ``base_link``:
  position 0, attitude ``rot_n_vehicle``, twist 0) at ``output_rate_hz``, stamped
  ``t_j = round(j * 1e9 / output_rate_hz)``, j >= 1;
* ``/rins/imu/temperature`` (sensor_msgs/Temperature [degC], frame ``rins_imu``) at
  ``output_rate_hz``: the IMU block temperature of the model at ``t_j``;
* ``/rins/imu/error_model`` (rins_msgs/ImuErrorModel, RELIABLE, TRANSIENT_LOCAL, depth 1):
  the values in effect (random constants drawn), latched once at start;
* ``/tf`` (tf2_msgs/TFMessage): the true vehicle pose ``map -> base_link`` at the truth
  output stamps (``map``: ENU fixed at the site), and, latched on ``/tf_static``, the site
  in the Earth-fixed frame ``earth -> map`` (ECEF, REP-105);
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
from geometry_msgs.msg import Quaternion
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import Imu, NavSatFix, NavSatStatus, Temperature
from tf2_msgs.msg import TFMessage

from rins_common import site as _site
from rins_common import topics
from rins_common.config import Key, Section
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
from rins_common.timing import sample_index, sample_times_ns
from rins_common.units import DEG, NS
from rins_kinematics.truth import truth_state
from rins_kinematics.two_axis import truth_for
from rins_msgs.msg import FlowAck, ImuErrorModel
from rins_turntable import config as _turntable

from .config import SECTION, ImuConfig
from .model import ImuModel, temperature_degc

NODE_NAME = "imu_sim"

#: The node's own key besides imu.*, site.* and turntable.*.
OUTPUT_SECTION = Section("", (
    Key("output_rate_hz", 1.0, "rate of /rins/truth/fix, /rins/truth/odom and "
        "/rins/imu/temperature [Hz]", lo=0.0, lo_open=True, hi=2000.0),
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
        out_rate = declare_section(self, OUTPUT_SECTION)["output_rate_hz"]
        reject_undeclared(self)     # a misspelt or prefixed key is an error, not a default
        self.output_rate_hz = OUTPUT_SECTION.items[0].validate(out_rate, "output_rate_hz")
        # parameter names are the keys without "imu.": so are the error messages
        self.config = ImuConfig.from_dict(imu_values, prefix="")
        self.site = _site.Site.from_dict(site_values, prefix="site")
        self.turntable = _turntable.TurntableConfig.from_dict(tt_values, prefix="turntable")
        self.schedule = self.turntable.schedule()
        self.rate_hz = self.config.rate_hz
        self.truth = truth_for(self.schedule, self.site, self.config.lever_arm_m)
        self.model = ImuModel(self.config)

        self._next_k = 1            # next IMU sample number
        self._next_j = 1            # next output-rate sample number
        self._published = 0
        self._started = False
        self._imu_pub = self.create_publisher(Imu, topics.IMU_RAW, SAMPLE_QOS)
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
        self.get_logger().info(
            f"IMU {self.rate_hz:g} Hz, seed {self.config.seed}; {self.schedule.summary()}; "
            f"gyro bias {list(g.bias_deg_h)} deg/h, ARW {g.arw_deg_rth:g} deg/rt-h; "
            f"accel bias {list(a.bias_ug)} ug, VRW {a.vrw_ug_rthz:g} ug/rt-Hz")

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
            dth_m, dv_m, _ = self.model.measure(t_ns, dth, dv)
            self._publish_imu(t_ns, dth_m, dv_m)
            self._next_k = k1
        j_last = sample_index(self.output_rate_hz, clock_ns)
        if self._next_j <= j_last:
            t_out = sample_times_ns(self.output_rate_hz, self._next_j, j_last + 1)
            self._publish_outputs(t_out)
            self._next_j = j_last + 1

    # -- per-sample publication -----------------------------------------------------------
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
        truth = truth_state(self.site, t_ns)
        temps = temperature_degc(self.config.temperature, t_ns).tolist()
        fix = NavSatFix()
        fix.header.frame_id = topics.FRAME_VEHICLE
        fix.status.status = NavSatStatus.STATUS_FIX
        fix.status.service = NavSatStatus.SERVICE_GPS
        fix.latitude = truth.lat_rad / DEG
        fix.longitude = truth.lon_rad / DEG
        fix.altitude = truth.height_m
        fix.position_covariance_type = NavSatFix.COVARIANCE_TYPE_KNOWN   # exact: zero
        odom = Odometry()
        odom.header.frame_id = topics.FRAME_NAV
        odom.child_frame_id = topics.FRAME_VEHICLE
        temp = Temperature()
        temp.header.frame_id = topics.FRAME_IMU
        sec, nsec = np.divmod(t_ns, NS)
        pos_map, rot_map = self.site.pose_in_map(truth.lat_rad, truth.lon_rad, truth.height_m,
                                                 truth.rot_n_vehicle)
        for s, ns, p_m, q_m in zip(sec.tolist(), nsec.tolist(), pos_map.tolist(),
                                   rot_map.tolist()):
            self._tf_pub.publish(tf_message(
                transform_msg(s, ns, topics.FRAME_MAP, topics.FRAME_VEHICLE, q_m, p_m)))
        for s, ns, q, v, tc in zip(sec.tolist(), nsec.tolist(), truth.rot_n_vehicle.tolist(),
                                   truth.vel_n.tolist(), temps):
            for msg in (fix, odom, temp):
                msg.header.stamp.sec = s
                msg.header.stamp.nanosec = ns
            o = odom.pose.pose.orientation
            o.x, o.y, o.z, o.w = q
            lin = odom.twist.twist.linear
            lin.x, lin.y, lin.z = v
            temp.temperature = tc
            self._fix_pub.publish(fix)
            self._odom_pub.publish(odom)
            self._temp_pub.publish(temp)


def main(args: list[str] | None = None) -> int:
    """Run the node until shutdown; 2 on a bad parameter (one log line, no traceback)."""
    items = SECTION.items + (_site.SECTION, _turntable.SECTION) + OUTPUT_SECTION.items
    return run_node(ImuSimNode, NODE_NAME, Section("", items), args)


if __name__ == "__main__":
    sys.exit(main())
