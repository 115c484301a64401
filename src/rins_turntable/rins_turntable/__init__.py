"""Dual-axis gimbal (turntable) of the rotational INS: rotation sequences (yuan16, none) as a ROS-free schedule and the turntable node publishing the gimbal state and joint states."""
