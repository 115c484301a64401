# Example ROS 2 parameters file for imu_sim_node (the paper's Fig. 3 case: Gsf_xz = 5 arcsec):
#   ros2 run rins_imu_sim imu_sim_node --ros-args --params-file imu_sim.params.yaml
# Parameter names are the scenario keys: imu.* without the prefix, site.*, turntable.*;
# nesting is the same as in a scenario YAML. Every key, unit and default: docs/imu.md.
imu_sim:
  ros__parameters:
    use_sim_time: true
    rate_hz: 100.0
    seed: 0
    output_rate_hz: 1.0
    gyro:
      bias_deg_h: [0.0, 0.0, 0.0]
      misalignment_arcsec: {xy: 0.0, xz: 5.0, yx: 0.0, yz: 0.0, zx: 0.0, zy: 0.0}
    site:
      latitude_deg: 36.0
      longitude_deg: 127.0
      height_m: 0.0
    turntable:
      sequence: yuan16
      rate_deg_s: 12.0
      stop_s: 30.0
