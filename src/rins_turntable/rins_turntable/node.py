"""The turntable node: the gimbal's state in simulated time (a thin layer over the core).

Parameters (read-only, declared with descriptors and ranges from
:data:`rins_turntable.config.SECTION`): ``turntable.sequence``, ``turntable.rate_deg_s``,
``turntable.stop_s``, ``turntable.accel_deg_s2``, ``turntable.publish_rate_hz``,
``turntable.tf_rate_hz``, ``turntable.encoder.*`` (resolution, latency, seed and each
joint's ``outer.*`` / ``inner.*`` angle errors), and ``rate_hz``
(the IMU rate, passed by the orchestrator; the publication rate unless
``turntable.publish_rate_hz`` > 0). A bad value: one error line, exit status 2.

Topics (QoS from :mod:`rins_common.topics`):

* subscribes ``/clock`` (rosgraph_msgs/Clock, RELIABLE, KEEP_LAST 5000);
* publishes ``/rins/gimbal/state`` (rins_msgs/GimbalState) and
  ``/rins/gimbal/joint_states`` (sensor_msgs/JointState: ``rins_outer``, ``rins_inner``,
  position and velocity), RELIABLE, KEEP_LAST ``SAMPLE_QUEUE_DEPTH``, VOLATILE, stamped
  exactly at the sample times ``t_k = round(k * 1e9 / rate)``, k >= 1;
* publishes ``/tf`` (tf2_msgs/TFMessage: ``base_link -> rins_outer -> rins_imu`` from the
  true joint angles, at ``turntable.tf_rate_hz`` stamps ``round(j * 1e9 / tf_rate)``) and,
  latched, ``/robot_description`` (std_msgs/String: the gimbal's URDF from
  ``share/rins_turntable/urdf``, as robot_state_publisher publishes it);
* publishes ``/rins/flow/ack`` (rins_msgs/FlowAck, RELIABLE, depth 1000).

Flow control (producer side, see :mod:`rins_common.topics`): nothing is published before
the first ``/clock``; until then a steady-clock timer sends a ready ack every 0.2 s
(``stamp_ns = -1``, ``count`` = subscriptions matched on ``/rins/gimbal/state``). On each
``/clock`` message every sample with ``t_k <= clock`` not yet published is published, in
order, computed in chunks by one vectorised :meth:`EncoderModel.read` call each.
"""
from __future__ import annotations

import sys

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from rins_common import topics
from rins_common.config import Key, Section
from rins_common.ros_params import (
    ACK_QOS,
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
from rins_common.units import NS
from rins_kinematics.schedule import JOINT_NAMES, GimbalSample
from rins_msgs.msg import FlowAck, GimbalState

from .config import SECTION, TurntableConfig
from .encoder import joint_rotations
from .urdf import gimbal_urdf

NODE_NAME = "turntable"

#: The node's own key besides ``turntable.*``: the IMU sample rate.
RATE_SECTION = Section("", (
    Key("rate_hz", 100.0, "sample rate of the gimbal state [Hz]: the IMU rate (the orchestrator "
        "passes imu.rate_hz); turntable.publish_rate_hz > 0 overrides it", lo=0.0, lo_open=True,
        hi=2000.0),
))

#: Samples computed and published per vectorised call (bounds memory on a clock jump).
CHUNK_SAMPLES = 4096
#: Ready-ack period on the steady clock [s].
READY_ACK_PERIOD_S = 0.2



class TurntableNode(Node):
    """Publishes the gimbal state at every sample time the simulated clock releases.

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
        values = declare_section(self, SECTION, prefix="turntable")
        rate = declare_section(self, RATE_SECTION)["rate_hz"]
        reject_undeclared(self)
        rate = RATE_SECTION.items[0].validate(rate, "rate_hz")
        self.config = TurntableConfig.from_dict(values, prefix="turntable")
        self.schedule = self.config.schedule()
        # the joints follow the command with the servo errors (turntable.servo.*): the
        # encoders read the angles they really reach
        self.joint_schedule = self.config.joint_schedule()
        self.encoder = self.config.encoder_model()
        self.rate_hz = self.config.publish_rate(rate)
        self._next_k = 1          # next sample number to publish
        self._published = 0
        self._started = False
        self._state_pub = self.create_publisher(GimbalState, topics.GIMBAL_STATE, SAMPLE_QOS)
        self._joint_pub = self.create_publisher(JointState, topics.GIMBAL_JOINTS, SAMPLE_QOS)
        self._ack_pub = self.create_publisher(FlowAck, topics.FLOW_ACK, ACK_QOS)
        self._tf_rate_hz = self.config.tf_rate_hz
        self._next_j = 1          # next /tf stamp number
        self._tf_pub = (self.create_publisher(TFMessage, topics.TF, TF_QOS)
                        if self._tf_rate_hz > 0 else None)
        self._urdf_pub = self.create_publisher(String, topics.ROBOT_DESCRIPTION, TF_STATIC_QOS)
        self._urdf_pub.publish(String(data=gimbal_urdf()))
        # stamps come from the sample numbers, never from the node's clock; sim time only
        # keeps the node's own clock (logging) consistent with the graph
        self._clock_sub = use_sim_clock(self, self._on_clock)
        self._wall = Clock(clock_type=ClockType.SYSTEM_TIME)
        self._ack_timer = self.create_timer(READY_ACK_PERIOD_S, self._ready_ack,
                                            clock=Clock(clock_type=ClockType.STEADY_TIME))
        # reused message objects: publish() serialises immediately
        self._state_msg = GimbalState()
        self._state_msg.header.frame_id = topics.FRAME_VEHICLE
        self._joint_msg = JointState()
        self._joint_msg.header.frame_id = topics.FRAME_VEHICLE
        self._joint_msg.name = list(JOINT_NAMES)
        self.get_logger().info(
            f"{self.schedule.summary()}; {self.rate_hz:g} Hz; encoder {self.encoder!r}")

    @property
    def published(self) -> int:
        """Samples published so far (on each of the two sample topics)."""
        return self._published

    # -- flow control ---------------------------------------------------------------------
    def _ready_ack(self) -> None:
        if self._started:
            return
        msg = FlowAck()
        msg.header.stamp = self._wall.now().to_msg()
        msg.node = self.get_name()
        msg.stamp_ns = -1
        msg.count = self._state_pub.get_subscription_count()
        self._ack_pub.publish(msg)

    def _on_clock(self, msg: ClockMsg) -> None:
        clock_ns = msg.clock.sec * NS + msg.clock.nanosec
        if not self._started:
            self._started = True
            self._ack_timer.cancel()
        k_last = sample_index(self.rate_hz, clock_ns)
        while self._next_k <= k_last:   # a clock going backwards publishes nothing
            k1 = min(k_last + 1, self._next_k + CHUNK_SAMPLES)
            t_ns = sample_times_ns(self.rate_hz, self._next_k, k1)
            self._publish(self.encoder.read(self.joint_schedule, t_ns))
            self._next_k = k1
        if self._tf_pub is not None:
            self._publish_tf(clock_ns)

    # -- messages -------------------------------------------------------------------------
    def _publish(self, s: GimbalSample) -> None:
        sec, nsec = np.divmod(s.t_ns, NS)
        cols = (sec.tolist(), nsec.tolist(), s.cycle.tolist(), s.step.tolist(),
                s.phase.tolist(), s.time_in_step_s.tolist(), s.angles_rad.tolist(),
                s.rates_rad_s.tolist(), s.rot_vehicle_imu.tolist(), s.omega_vi_i.tolist())
        st, js = self._state_msg, self._joint_msg
        for sec_i, nsec_i, cyc, step, phase, tis, ang, rate, q, w in zip(*cols):
            st.header.stamp.sec = sec_i
            st.header.stamp.nanosec = nsec_i
            st.cycle = cyc
            st.step = step
            st.phase = phase
            st.time_in_step_s = tis
            st.outer_angle_rad, st.inner_angle_rad = ang
            st.outer_rate_rad_s, st.inner_rate_rad_s = rate
            o = st.orientation
            o.x, o.y, o.z, o.w = q
            v = st.omega_vb_imu
            v.x, v.y, v.z = w
            self._state_pub.publish(st)
            js.header.stamp = st.header.stamp
            js.position = ang
            js.velocity = rate
            self._joint_pub.publish(js)
        self._published += len(cols[0])

    def _publish_tf(self, clock_ns: int) -> None:
        """The joint transforms at every /tf stamp up to ``clock_ns``, true angles."""
        j_last = sample_index(self._tf_rate_hz, clock_ns)
        if self._next_j > j_last:
            return
        t_ns = sample_times_ns(self._tf_rate_hz, self._next_j, j_last + 1)
        self._next_j = j_last + 1
        q_outer, q_inner = joint_rotations(self.joint_schedule.state(t_ns).angles_rad)
        sec, nsec = np.divmod(t_ns, NS)
        for s, ns, qo, qi in zip(sec.tolist(), nsec.tolist(), q_outer.tolist(), q_inner.tolist()):
            self._tf_pub.publish(tf_message(
                transform_msg(s, ns, topics.FRAME_VEHICLE, topics.FRAME_OUTER, qo),
                transform_msg(s, ns, topics.FRAME_OUTER, topics.FRAME_IMU, qi)))


def main(args: list[str] | None = None) -> int:
    """Run the node until shutdown; 2 on a bad parameter (one log line, no traceback)."""
    return run_node(TurntableNode, NODE_NAME, Section("", (SECTION,) + RATE_SECTION.items), args)


if __name__ == "__main__":
    sys.exit(main())
