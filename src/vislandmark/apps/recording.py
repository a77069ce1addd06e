"""A simulated drive written as a ROS bag: its frames, its odometry and its true poses.

:func:`record_drive` writes a :class:`~vislandmark.synth.drive.Drive` the way a vehicle's
recorder would, so that every command that reads bags can be run on a drive with truth.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from .._validate import check_choice, check_type
from ..sources.bags import BagWriter
from ..synth.drive import Drive
from ..tracking.motion import Odometry

CAMERA_TOPIC = "/camera/image_raw"
"""Topic of the frames (``sensor_msgs/Image`` mono8, or ``.../compressed`` for PNG)."""

ODOM_TOPIC = "/odom"
"""Topic of the odometry, ``nav_msgs/Odometry`` in frame ``odom``."""

TRUTH_TOPIC = "/truth"
"""Topic of the true poses, ``geometry_msgs/PoseStamped`` in frame ``map``, one per frame."""


def record_drive(
    drive: Drive,
    path,
    format: str = "mcap",
    *,
    compressed: bool = False,
    topic: str = CAMERA_TOPIC,
) -> None:
    """Write a drive as a bag: the frames, ``/odom`` and ``/truth``, stamped in time order.

    Parameters
    ----------
    drive : Drive
    path : str or path
        The bag to create, written whole or not at all (see
        :class:`~vislandmark.sources.bags.BagWriter`): with ``"mcap"``, ``NAME.mcap`` one MCAP
        file, any other name a ROS 2 bag folder.
    format : {"mcap", "rosbag2", "rosbag1"}
    compressed : bool, keyword only
        Frames as ``sensor_msgs/CompressedImage`` PNG on ``topic + "/compressed"`` instead of
        ``sensor_msgs/Image`` mono8 on ``topic``.
    topic : str, keyword only
        The camera topic.
    """
    check_type(drive, "drive", Drive)
    check_choice(format, "format", ("mcap", "rosbag2", "rosbag1"))
    odo = drive.odometry
    events = [(float(s), 1, i) for i, s in enumerate(odo.stamp)]
    events += [(float(s), 0, i) for i, s in enumerate(drive.stamps)]
    events.sort()
    with BagWriter(path, format) as bag:
        types = {name: bag.type(name) for name in _TYPES}
        images = drive.images()
        for stamp, kind, i in events:
            if kind == 1:
                bag.write(ODOM_TOPIC, stamp, _odometry_msg(bag, types, odo, i))
                continue
            image = next(images)
            header = bag.header(stamp, "camera")
            if compressed:
                ok, png = cv2.imencode(".png", image)
                msg = types["sensor_msgs/msg/CompressedImage"](
                    header=header, format="png", data=np.frombuffer(png.tobytes(), np.uint8)
                )
                bag.write(topic + "/compressed", stamp, msg)
            else:
                h, w = image.shape
                msg = types["sensor_msgs/msg/Image"](
                    header=header,
                    height=h,
                    width=w,
                    encoding="mono8",
                    is_bigendian=0,
                    step=w,
                    data=image.reshape(-1),
                )
                bag.write(topic, stamp, msg)
            x, y, h = drive.truth[i]
            truth = types["geometry_msgs/msg/PoseStamped"](
                header=bag.header(stamp, "map"), pose=_pose_msg(types, x, y, h)
            )
            bag.write(TRUTH_TOPIC, stamp, truth)


_TYPES = (
    "sensor_msgs/msg/Image",
    "sensor_msgs/msg/CompressedImage",
    "nav_msgs/msg/Odometry",
    "geometry_msgs/msg/PoseStamped",
    "geometry_msgs/msg/PoseWithCovariance",
    "geometry_msgs/msg/TwistWithCovariance",
    "geometry_msgs/msg/Twist",
    "geometry_msgs/msg/Vector3",
    "geometry_msgs/msg/Pose",
    "geometry_msgs/msg/Point",
    "geometry_msgs/msg/Quaternion",
)


def _pose_msg(types, x: float, y: float, heading: float):
    """A ``geometry_msgs/Pose`` on the floor: (x, y, 0) and the yaw ``heading`` (radians)."""
    return types["geometry_msgs/msg/Pose"](
        position=types["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=0.0),
        orientation=types["geometry_msgs/msg/Quaternion"](
            x=0.0, y=0.0, z=math.sin(heading / 2), w=math.cos(heading / 2)
        ),
    )


def _odometry_msg(bag, types, odo: Odometry, i: int):
    zero = types["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
    return types["nav_msgs/msg/Odometry"](
        header=bag.header(float(odo.stamp[i]), "odom"),
        child_frame_id="base_link",
        pose=types["geometry_msgs/msg/PoseWithCovariance"](
            pose=_pose_msg(types, odo.x[i], odo.y[i], odo.heading[i]), covariance=np.zeros(36)
        ),
        twist=types["geometry_msgs/msg/TwistWithCovariance"](
            twist=types["geometry_msgs/msg/Twist"](linear=zero, angular=zero),
            covariance=np.zeros(36),
        ),
    )
