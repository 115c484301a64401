"""ROS-free foundations of rins: units, WGS-84 Earth model, rotations, configuration keys and
the scenario schema with the built-in scenarios.
"""
