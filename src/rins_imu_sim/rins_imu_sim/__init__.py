"""IMU emulator of the rotational INS: the gyro/accelerometer error model and noise applied to
the exact truth increments (rins_kinematics), and the IMU node.
"""
