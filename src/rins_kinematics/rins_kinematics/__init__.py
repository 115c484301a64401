"""ROS-free kinematics shared by the simulator, the analytic model and the vehicle models: the
gimbal rotation sequences (schedule) and the exact truth increments of a known motion on the
WGS-84 Earth.
"""
