"""/tf messages from arrays (ROS-aware, like :mod:`rins_common.ros_params`).

One builder for every node that publishes transforms (the turntable's joints, the truth
and the INS vehicle poses, the static ``earth -> map``), so the stamp, frame and
quaternion conventions (scalar-last, child axes into parent axes, REP-103) are written once.
"""
from __future__ import annotations

from collections.abc import Sequence

from geometry_msgs.msg import TransformStamped
from tf2_msgs.msg import TFMessage


def transform_msg(sec: int, nsec: int, parent: str, child: str, rot: Sequence[float],
                  pos: Sequence[float] = (0.0, 0.0, 0.0)) -> TransformStamped:
    """The transform ``parent -> child``: the child frame's pose in the parent frame.

    Parameters
    ----------
    sec, nsec : int
        Stamp (simulated time).
    parent, child : str
        ``header.frame_id`` and ``child_frame_id``.
    rot : (4,)
        Quaternion ``[x, y, z, w]`` rotating child-frame vectors into the parent frame.
    pos : (3,)
        Origin of the child frame in parent axes [m].
    """
    tf = TransformStamped()
    tf.header.stamp.sec, tf.header.stamp.nanosec = int(sec), int(nsec)
    tf.header.frame_id, tf.child_frame_id = parent, child
    r, t = tf.transform.rotation, tf.transform.translation
    r.x, r.y, r.z, r.w = (float(v) for v in rot)
    t.x, t.y, t.z = (float(v) for v in pos)
    return tf


def tf_message(*transforms: TransformStamped) -> TFMessage:
    """A ``tf2_msgs/TFMessage`` carrying ``transforms``."""
    return TFMessage(transforms=list(transforms))


__all__ = ["transform_msg", "tf_message"]
