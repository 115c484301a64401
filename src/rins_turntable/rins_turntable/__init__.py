"""Dual-axis gimbal (turntable) of the rotational INS: the encoder model and the turntable node
publishing the gimbal state and joint states of a rins_kinematics schedule.
"""
