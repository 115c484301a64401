description: "paper-fig3's gyro misalignment xz = 5 arcsec with the gimbal held still: only the Earth rate drives it (Gsf_xz W sinL ~ 2e-4 deg/h)"
duration_s: 86400
site: {latitude_deg: 36.0, longitude_deg: 127.0, height_m: 0.0}
turntable: {sequence: none}
imu:
  rate_hz: 100.0
  gyro: {misalignment_arcsec: {xz: 5.0}}
