description: "no IMU error, a great-circle transit at 15 kn from 89 N heading north across the North Pole (at 4.0 h), moderate sea, height held to an external reference (0.05 m noise)"
duration_s: 43200
site: {latitude_deg: 89.0, longitude_deg: 127.0, height_m: 0.0}
vehicle: {motion: transit, heading_deg: 0.0, speed_kn: 15.0, sea_state: moderate}
turntable: {sequence: yuan16}
imu: {rate_hz: 100.0}
ins: {mechanization: wander, height_reference: external}
