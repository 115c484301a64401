"""IMU emulator of the rotational INS: exact truth increments of the rotating IMU block on the WGS-84 Earth, the gyro/accelerometer error model and noise, and the IMU node."""
