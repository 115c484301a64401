description: "Kim 2018 Fig. 2: yuan16 at 36 N 127 E, gyro bias 0.01 deg/h on x only, no noise"
duration_s: 86400
site: {latitude_deg: 36.0, longitude_deg: 127.0, height_m: 0.0}
turntable: {sequence: yuan16, rate_deg_s: 12.0, stop_s: 30.0}
imu:
  rate_hz: 100.0
  gyro: {bias_deg_h: [0.01, 0.0, 0.0]}
