# An 8-step indexing scheme: the first half of yuan16 (steps 1-8), 360 s cycle, here with
# acceleration-limited turns (6 deg/s^2: 2 s ramps, 17 s turns, still exactly 180 deg).
#
# Use: --set turntable.sequence=schedule-8step.yaml
# The mean attitude over the cycle is zero (stops and turns cancel), but the attitude
# error a body-x rate error builds up, psi_n(t) = integral of C[n, x], runs 0, 2, 4, 2, 0
# (units 1/w_R) and never goes negative: its cycle mean is 2.5 / w_R = 11.9 s times the
# rate error (for constant-rate turns). yuan16's reversed second half mirrors it to zero.
name: eight-step
description: "steps 1-8 of yuan16 with 6 deg/s^2 ramps, 376 s cycle: mean attitude zero, first moment not"
steps:
  - {label: "1", axis: "+U", angle_deg: 180.0, rate_deg_s: 12.0, stop_s: 30.0, accel_deg_s2: 6.0}
  - {label: "2", axis: "+E", angle_deg: 180.0, rate_deg_s: 12.0, stop_s: 30.0, accel_deg_s2: 6.0}
  - {label: "3", axis: "-U", angle_deg: 180.0, rate_deg_s: 12.0, stop_s: 30.0, accel_deg_s2: 6.0}
  - {label: "4", axis: "-E", angle_deg: 180.0, rate_deg_s: 12.0, stop_s: 30.0, accel_deg_s2: 6.0}
  - {label: "5", axis: "-E", angle_deg: 180.0, rate_deg_s: 12.0, stop_s: 30.0, accel_deg_s2: 6.0}
  - {label: "6", axis: "-U", angle_deg: 180.0, rate_deg_s: 12.0, stop_s: 30.0, accel_deg_s2: 6.0}
  - {label: "7", axis: "+E", angle_deg: 180.0, rate_deg_s: 12.0, stop_s: 30.0, accel_deg_s2: 6.0}
  - {label: "8", axis: "+U", angle_deg: 180.0, rate_deg_s: 12.0, stop_s: 30.0, accel_deg_s2: 6.0}
