# The IMU error values in effect for a run, latched once per run (transient-local QoS).
# Axes are those of the IMU block, rins_imu. Units are in the field names:
# deg_h = deg/h, ppm = 1e-6, arcsec = arc seconds, ug = micro-g (1e-6 * 9.80665 m/s^2),
# deg_rth = deg/sqrt(h), ug_rthz = ug/sqrt(Hz).

# Order of the six entries of the *_misalignment_arcsec arrays. Entry "ij" is the paper's
# Gsf_ij (Kim et al. 2018, eq. 4): row i, column j of the misalignment matrix, so sensor i
# reads an extra Gsf_ij * input_j.
string MISALIGNMENT_ORDER="xy,xz,yx,yz,zx,zy"

# stamp: when the model was latched (simulated time). frame_id: rins_imu.
std_msgs/Header header

# Seed of the noise generators (imu.seed).
uint64 seed

# Gyroscopes: constant bias [x, y, z], deg/h.
float64[3] gyro_bias_deg_h
# Gyroscopes: scale-factor error [x, y, z], ppm.
float64[3] gyro_scale_factor_ppm
# Gyroscopes: misalignment, in MISALIGNMENT_ORDER, arcsec.
float64[6] gyro_misalignment_arcsec
# Gyroscopes: angle random walk, deg/sqrt(h).
float64 gyro_arw_deg_rth

# Accelerometers: constant bias [x, y, z], ug.
float64[3] accel_bias_ug
# Accelerometers: scale-factor error [x, y, z], ppm.
float64[3] accel_scale_factor_ppm
# Accelerometers: misalignment, in MISALIGNMENT_ORDER, arcsec.
float64[6] accel_misalignment_arcsec
# Accelerometers: velocity random walk, ug/sqrt(Hz).
float64 accel_vrw_ug_rthz

# The complete resolved IMU error model as YAML, every key (including those not
# carried by the fields above), with the same key names as the scenario's imu section.
string yaml
