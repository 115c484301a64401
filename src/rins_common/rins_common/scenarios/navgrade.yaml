description: "realistic navigation-grade RLG/accelerometer set, every error term on, with noise (values: see README)"
duration_s: 86400
site: {latitude_deg: 36.0, longitude_deg: 127.0, height_m: 0.0}
turntable: {sequence: yuan16}
imu:
  rate_hz: 100.0
  seed: 1
  # the IMU engineer fills in the full error set (issue 4); keys documented in README
