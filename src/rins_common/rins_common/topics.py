"""Topic names and the flow-control protocol constants shared by every node (ROS-free).

The nodes turn these into ``rclpy`` QoS profiles; keeping the numbers here means
the orchestrator, the recorder, the player and the nodes can never disagree.

Flow control (the graph is lossless at every speed)
---------------------------------------------------
* The orchestrator publishes ``/clock``; producers (turntable, IMU) publish every
  sample whose stamp is ``<=`` the newest clock time, in stamp order, and nothing
  before the first clock message.
* Consumers (INS, recorder) publish :data:`FLOW_ACK` (rins_msgs/FlowAck) with the
  stamp of the newest IMU sample they consumed; ``stamp_ns = -1`` means *ready*.
  Producers publish a ready ack whose ``count`` is the number of subscriptions
  matched on their sample topics, so the orchestrator starts the clock only when
  every data path is connected (nothing is published into the void).
* The orchestrator never advances the clock more than the flow window beyond the
  slowest consumer's ack, and the reliable queues are deeper than that window, so
  no sample can be dropped.
"""
from __future__ import annotations

CLOCK = "/clock"
GIMBAL_STATE = "/rins/gimbal/state"
GIMBAL_JOINTS = "/rins/gimbal/joint_states"
IMU_RAW = "/rins/imu/data_raw"
IMU_TEMPERATURE = "/rins/imu/temperature"
IMU_ERROR_MODEL = "/rins/imu/error_model"
TRUTH_FIX = "/rins/truth/fix"
TRUTH_ODOM = "/rins/truth/odom"
INS_FIX = "/rins/ins/fix"
INS_ODOM = "/rins/ins/odom"
INS_IMU = "/rins/ins/imu"
INS_ERROR = "/rins/ins/error"
#: The INS's self-alignment result (``rins_msgs/Alignment``, latched), once, at its end.
INS_ALIGNMENT = "/rins/ins/alignment"
#: The INS's external height reference (``ins.height_reference: external``; published by
#: imu_sim_node just before each IMU sample): ``geometry_msgs/PointStamped``, one per IMU
#: sample at its stamp,
#: frame base_link, ``point.z`` = height above the WGS-84 ellipsoid [m] (truth plus
#: ``ins.height_reference_noise_m``: ``rins_imu_sim.height_reference``); the INS pairs it
#: with the IMU sample of the same stamp (NaN, the loop coasting, when it is missing).
HEIGHT_REFERENCE = "/rins/aiding/height"
SCENARIO = "/rins/scenario"
FLOW_ACK = "/rins/flow/ack"
DIAGNOSTICS = "/diagnostics"
TF = "/tf"
TF_STATIC = "/tf_static"
ROBOT_DESCRIPTION = "/robot_description"

#: Frames.
FRAME_VEHICLE = "base_link"
FRAME_IMU = "rins_imu"
#: /tf frames: the local-level ENU frame fixed at the start point (REP-105 ``map``; the
#: frame of the odometry topics too), the ECEF ``earth`` above it, the gimbal's outer
#: ring, and the INS's own estimate of base_link.
FRAME_MAP = "map"
FRAME_NAV = FRAME_MAP
FRAME_EARTH = "earth"
FRAME_OUTER = "rins_outer"
FRAME_INS_VEHICLE = "rins_ins/base_link"
JOINT_OUTER = "rins_outer"
JOINT_INNER = "rins_inner"

#: Reliable KEEP_LAST depth for sample topics: far deeper than the flow window.
SAMPLE_QUEUE_DEPTH = 5000
#: Reliable KEEP_LAST depth of /clock. A paced clock steps once per IMU sample, so a
#: consumer a whole flow window behind (the recorder) may have as many clock messages
#: waiting as samples: the same depth (100 would be 0.5 s at 200 Hz, less than the window).
CLOCK_QUEUE_DEPTH = SAMPLE_QUEUE_DEPTH
#: Reliable KEEP_LAST depth of /rins/flow/ack (at most about one ack per clock step and
#: consumer: 800 in a 2 s window at 200 Hz).
ACK_QUEUE_DEPTH = 1000
#: Largest simulated time [s] the clock may run ahead of the slowest consumer.
FLOW_WINDOW_S = 2.0
#: Consumers acknowledge at least every this many IMU samples.
ACK_EVERY_SAMPLES = 10
