# Navigation error of the INS against the truth at one instant. Errors are INS - truth.

# Bit flags of 'status' (combined with bitwise OR; STATUS_OK when none is set).
uint16 STATUS_OK=0               # no problem seen
uint16 STATUS_GIMBAL_MISSING=1   # an IMU sample had no gimbal state for its stamp
uint16 STATUS_IMU_GAP=2          # IMU samples missing (stamp step larger than the IMU period)
uint16 STATUS_NONFINITE=4        # a non-finite (NaN/inf) IMU or gimbal value was rejected
uint16 STATUS_DUPLICATE=8        # a sample with an already consumed stamp was dropped
uint16 STATUS_BACKWARDS=16       # a sample older than the last consumed one was dropped
uint16 STATUS_CLOCK_JUMP=32      # simulated time jumped (e.g. /clock reset)
uint16 STATUS_NO_TRUTH=64        # no truth available for this stamp; errors are not valid

# stamp: time of the navigation solution (simulated time). frame_id: the local-level ENU
# navigation frame of the solution (e.g. "map": ENU at the site).
std_msgs/Header header

# Bitwise OR of the STATUS_* flags above.
uint16 status

# Position error. Latitude error in metres is dlat_rad * (M + h) with M the WGS-84
# meridian radius; longitude error is dlon_rad * (N + h) * cos(lat) with N the prime
# vertical radius. m, m, m (height positive up).
float64 lat_error_m
float64 lon_error_m
float64 height_error_m
# The same latitude and longitude errors as angles (dlat, dlon), arcsec.
float64 lat_error_arcsec
float64 lon_error_arcsec

# Velocity error in the local-level ENU frame (x east, y north, z up), m/s.
geometry_msgs/Vector3 velocity_error_enu

# Attitude error of the vehicle (base_link) in the ENU frame: roll, pitch and heading (yaw)
# differences, each wrapped to [-pi, pi), rad.
float64 roll_error_rad
float64 pitch_error_rad
float64 heading_error_rad

# Horizontal radial position error sqrt(lat_error_m^2 + lon_error_m^2), m and
# international nautical miles (1 nmi = 1852 m).
float64 radial_error_m
float64 radial_error_nmi

# IMU samples consumed by the INS so far, count.
uint64 imu_samples

# Event counters since the start, count (see the STATUS_* flags).
uint64 gaps
uint64 duplicates
uint64 nonfinite
uint64 backwards
uint64 gimbal_missing
