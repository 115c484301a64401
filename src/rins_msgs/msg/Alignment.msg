# The INS's self-alignment (ins.alignment: gyrocompass), published once, when it ends, on a
# latched topic (transient local). Errors are INS - truth at the end of the alignment: the
# aligned vehicle attitude (the aligned block attitude un-rotated with the gimbal reading
# there) against the true vehicle attitude, as roll, pitch and heading (yaw) differences
# wrapped to [-pi, pi), the convention of NavError's attitude errors. NaN when the truth
# was not available (an INS without the truth topics).

# stamp: end of the alignment (simulated time), where navigation starts. frame_id: map
# (ENU at the site), the frame of 'orientation'.
std_msgs/Header header

# Length of the alignment (coarse + fine), s.
float64 duration_s

# Aligned vehicle attitude base_link -> ENU.
geometry_msgs/Quaternion orientation

# Attitude errors, rad.
float64 roll_error_rad
float64 pitch_error_rad
float64 heading_error_rad

# The fine-alignment filter's 1-sigma of the attitude error about east, north, up, rad.
float64[3] attitude_sigma_rad
