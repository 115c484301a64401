description: "paper-fig2's gyro bias 0.01 deg/h (x) with the gimbal held still: the classical strapdown response"
duration_s: 86400
site: {latitude_deg: 36.0, longitude_deg: 127.0, height_m: 0.0}
turntable: {sequence: none}
imu:
  rate_hz: 100.0
  gyro: {bias_deg_h: [0.01, 0.0, 0.0]}
