# Flow control: a consumer tells the orchestrator how far it has consumed, so that
# producers running at --speed max never get more than a window ahead (no sample lost).

# stamp: wall-clock or simulated time at which the acknowledgement was sent (informative).
# frame_id: empty.
std_msgs/Header header

# Name of the consuming node (e.g. "ins").
string node

# Stamp of the newest sample consumed, simulated time in ns since the epoch of /clock.
int64 stamp_ns

# Samples consumed since the start, count.
uint64 count
