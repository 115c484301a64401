description: "no sensor error, yuan16: the numerical floor of the emulator"
duration_s: 86400
site: {latitude_deg: 36.0, longitude_deg: 127.0, height_m: 0.0}
turntable: {sequence: yuan16}
imu: {rate_hz: 100.0}
