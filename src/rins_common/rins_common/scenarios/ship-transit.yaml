description: "navgrade errors, yuan16, the ship under way at 15 kn on a great circle from the paper's site, initial heading 045, moderate sea"
duration_s: 86400
site: {latitude_deg: 36.0, longitude_deg: 127.0, height_m: 0.0}
vehicle: {motion: transit, heading_deg: 45.0, speed_kn: 15.0, sea_state: moderate}
turntable: {sequence: yuan16}
ins: {mechanization: wander, alignment: truth}   # under way from t = 0: no pier phase to align at, and a moving-base alignment needs a velocity reference (docs/navigation.md, Self-alignment)
imu:
  # A marine navigation-grade RLG/pendulous-accelerometer IMU of the class the paper's
  # RINS is built on (values and their justification: docs/imu.md, "navgrade").
  rate_hz: 100.0
  seed: 1
  lever_arm_m: [0.0, 0.0, 0.0]               # zero here (the ship figures are without it); a lever arm under way is modelled in batch and run alike
  gyro:
    bias_deg_h: [0.003, -0.002, 0.0025]        # residual constant bias after calibration
    bias_sigma_deg_h: 0.001                    # turn-on to turn-on repeatability (drawn)
    scale_factor_ppm: [3.0, -2.0, 4.0]
    scale_factor_sigma_ppm: 1.0
    scale_factor_asymmetry_ppm: [0.5, -0.4, 0.3]
    misalignment_arcsec: {xy: 3.0, xz: -4.0, yx: 2.0, yz: 5.0, zx: -3.0, zy: 2.0}
    misalignment_sigma_arcsec: 1.0
    dynamic_misalignment_arcsec_per_deg_s: {xy: 0.01, xz: 0.02, yx: -0.01, yz: -0.02, zx: 0.01, zy: 0.01}
    g_sensitivity_deg_h_per_g: [0.0002, -0.0001, 0.0002]
    g_sensitivity_cross_deg_h_per_g: {xy: 0.0001, xz: -0.0001, yx: 0.0001, yz: 0.0001, zx: -0.0001, zy: 0.0001}
    arw_deg_rth: 0.0007
    bias_instability_deg_h: 0.0005
    bias_instability_tau_s: 3600.0
    rrw_deg_h_rth: 0.00005
    bias_tc_deg_h_per_degc: [0.00005, -0.00005, 0.00004]
    scale_factor_tc_ppm_per_degc: [0.1, 0.1, -0.1]
    pulse_weight_arcsec: 1.0
  accel:
    bias_ug: [30.0, -20.0, 25.0]
    bias_sigma_ug: 10.0
    scale_factor_ppm: [40.0, -30.0, 50.0]
    scale_factor_sigma_ppm: 10.0
    scale_factor_asymmetry_ppm: [5.0, -5.0, 5.0]
    quadratic_ug_per_g2: [10.0, 10.0, -10.0]
    misalignment_arcsec: {xy: 5.0, xz: -4.0, yx: 3.0, yz: 4.0, zx: -5.0, zy: 3.0}
    misalignment_sigma_arcsec: 2.0
    vrw_ug_rthz: 5.0
    bias_instability_ug: 2.0
    bias_instability_tau_s: 3600.0
    bias_tc_ug_per_degc: [1.0, -1.0, 1.0]
    scale_factor_tc_ppm_per_degc: [1.0, 1.0, 1.0]
    pulse_weight_mm_s: 0.05
  temperature:
    ambient_degc: 20.0                         # switched on at ambient ...
    warmup_rise_degc: 15.0                     # ... and warms up to 35 degC ...
    warmup_tau_s: 1800.0                       # ... with a 30 min time constant
    daily_amplitude_degc: 1.0                  # residual daily swing of the controlled block
    daily_period_s: 86400.0
    reference_degc: 35.0                       # calibrated at the operating temperature
