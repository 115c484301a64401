# A 4-step indexing scheme: steps 1-4 of yuan16 (+U, +E, -U, -E), 180 s cycle.
#
# Use: --set turntable.sequence=schedule-4step.yaml  (or a path to your own copy).
# The four stops visit diag(C) = (1,1,1), (-1,-1,1), (-1,1,-1), (1,-1,-1): each body
# axis spends equal time along + and - of every nav axis, so constant biases cancel at
# the stops. The two yaw turns, however, both sweep the body x axis through +N
# (sin > 0): averaged over the cycle, C[n, x] = 4 / (w_R * 180 s) = 0.106, i.e. about
# 10.6 % of a body-x gyro bias leaks into the north axis. yuan16 cancels this with the
# reversed turns of its second half (see docs/gimbal.md).
name: four-step
description: "steps 1-4 of yuan16 (+U +E -U -E), 180 s cycle: stops cancel, yaw-turn sine terms do not"
steps:
  - {label: "1", axis: "+U", angle_deg: 180.0, rate_deg_s: 12.0, stop_s: 30.0}
  - {label: "2", axis: "+E", angle_deg: 180.0, rate_deg_s: 12.0, stop_s: 30.0}
  - {label: "3", axis: "-U", angle_deg: 180.0, rate_deg_s: 12.0, stop_s: 30.0}
  - {label: "4", axis: "-E", angle_deg: 180.0, rate_deg_s: 12.0, stop_s: 30.0}
