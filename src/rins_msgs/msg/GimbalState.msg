# State of the dual-axis rotation gimbal that carries the IMU block (rins_imu).
#
# Joints (URDF-style names, also used in sensor_msgs/JointState):
#   rins_outer  rotates about base_link x, the roll axis;
#   rins_inner  rotates about rins_imu z, the yaw axis (carried by the outer joint).
# The attitude of the IMU block relative to the vehicle is
#   rot_vehicle_imu = Rx(outer_angle_rad) * Rz(inner_angle_rad)
# which rotates vectors expressed in rins_imu into base_link.
# At zero angles rins_imu is aligned with base_link.

# Values of 'phase'.
uint8 PHASE_STOP=0  # gimbal at rest (a stop of the rotation sequence)
uint8 PHASE_TURN=1  # gimbal turning

# stamp: sample time (simulated time, the same instant as the IMU sample it goes with).
# frame_id: base_link.
std_msgs/Header header

# Completed cycles of the rotation sequence since the start, count.
uint32 cycle
# 1-based index of the current step in the sequence; 0 when turntable.sequence is none.
uint16 step
# PHASE_STOP or PHASE_TURN.
uint8 phase
# Time since the current step (or phase of it) began, s.
float64 time_in_step_s

# Joint angles as reported by the encoders, unwrapped (not reduced to +-pi), rad.
# outer: about base_link x (roll axis); inner: about rins_imu z (yaw axis).
float64 outer_angle_rad
float64 inner_angle_rad

# Joint rates (time derivatives of the angles above), rad/s.
float64 outer_rate_rad_s
float64 inner_rate_rad_s

# rot_vehicle_imu = Rx(outer_angle_rad) * Rz(inner_angle_rad), from the reported angles:
# rotates vectors from rins_imu into base_link (unit quaternion, Hamilton convention).
geometry_msgs/Quaternion orientation

# Angular rate of the IMU block relative to base_link, expressed in rins_imu axes, rad/s.
geometry_msgs/Vector3 omega_vb_imu
