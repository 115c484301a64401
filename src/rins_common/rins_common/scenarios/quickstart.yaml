description: "the default of './rins run': paper-fig3's Gsf_xz = 5 arcsec for one 90 min Schuler period, IMU at 10 Hz so the graph finishes in about two minutes"
duration_s: 5400
site: {latitude_deg: 36.0, longitude_deg: 127.0, height_m: 0.0}
turntable: {sequence: yuan16, rate_deg_s: 12.0, stop_s: 30.0}
imu:
  rate_hz: 10.0
  gyro: {misalignment_arcsec: {xz: 5.0}}
