# Example route (docs/vehicle.md, "Routes"): a patrol box from the paper's site (36 N, 127 E),
# great-circle legs of 14-16 km joined by 600 m coordinated turns (0.10 m/s^2 at 15 kn),
# slowing to 12 kn on the third leg. After the last waypoint the ship holds its course.
# Use: ./rins batch --scenario ship-transit --set vehicle.route_file=route-patrol.yaml
name: patrol
description: "patrol box from the paper's site, 600 m turns, 15/12 kn"
waypoints:
  - {lat_deg: 36.10, lon_deg: 127.12}
  - {lat_deg: 36.20, lon_deg: 127.02}
  - {lat_deg: 36.10, lon_deg: 126.88}
  - {lat_deg: 36.00, lon_deg: 127.00}
speed_kn: [15, 15, 12, 15]
turn_radius_m: 600
speed_change_m_s2: 0.05
