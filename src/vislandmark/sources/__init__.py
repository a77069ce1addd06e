"""Frame sources (image files, videos, cameras, bags) and the one image reader: I/O alone.

:func:`open_source` opens what the user names (a device, a ROS bag, a video, a folder, a glob
pattern, an image file) as an iterator of :class:`CapturedFrame`; :func:`read_image` reads one
image file as a gray frame. What recognises their frames is in :mod:`vislandmark.apps`.

Modules: :mod:`~vislandmark.sources.frames` (what every source gives),
:mod:`~vislandmark.sources.files` (image and video files), :mod:`~vislandmark.sources.device`
(V4L2 cameras), :mod:`~vislandmark.sources.bags` (ROS bags and odometry: :class:`BagSource`,
:func:`read_odometry`, :class:`BagWriter`), :mod:`~vislandmark.sources.opening`
(:func:`open_source`).
"""

from .._progress import ProgressBar
from .bags import BagSource, BagWriter, Odometry, is_bag, read_odometry
from .device import MAX_DEVICE_INDEX, DeviceSource, device_frame, fit_frame
from .files import (
    IMAGE_SUFFIXES,
    MAX_PIXELS,
    ImageFileError,
    ImageSource,
    VideoSource,
    list_images,
    natural_key,
    read_image,
)
from .frames import (
    FRAME_SIZE,
    CapturedFrame,
    CaptureFactory,
    Dropped,
    Source,
    SourceError,
    SourceStats,
    parse_size,
)
from .opening import open_source

__all__ = [
    "FRAME_SIZE",
    "IMAGE_SUFFIXES",
    "MAX_DEVICE_INDEX",
    "MAX_PIXELS",
    "BagSource",
    "BagWriter",
    "CaptureFactory",
    "CapturedFrame",
    "DeviceSource",
    "Dropped",
    "ImageFileError",
    "ImageSource",
    "Odometry",
    "ProgressBar",
    "Source",
    "SourceError",
    "SourceStats",
    "VideoSource",
    "device_frame",
    "fit_frame",
    "is_bag",
    "list_images",
    "natural_key",
    "open_source",
    "parse_size",
    "read_image",
    "read_odometry",
]
