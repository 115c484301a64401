description: "no IMU error, the ship-transit motion (15 kn, heading 045, moderate sea), height held to an external reference (0.05 m noise): the moving-base floor"
duration_s: 86400
site: {latitude_deg: 36.0, longitude_deg: 127.0, height_m: 0.0}
vehicle: {motion: transit, heading_deg: 45.0, speed_kn: 15.0, sea_state: moderate}
turntable: {sequence: yuan16}
imu: {rate_hz: 100.0}
ins: {mechanization: wander, height_reference: external}
