"""Strapdown navigation of the rotational INS: un-rotation by the gimbal angles, WGS-84
strapdown mechanisation, stream synchronisation, and the INS node publishing fix, odometry
and navigation error.
"""
