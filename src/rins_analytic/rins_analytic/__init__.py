"""ROS-free analytic error model of the rotational INS: linear error dynamics, the sensor-error
inputs, the covariance tracker and the closed form of Kim et al. (2018).
"""
