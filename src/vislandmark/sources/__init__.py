"""Frame sources (image files, videos, cameras) and the streaming loop."""

from ._capture import (  # noqa: F401
    FRAME_SIZE,
    IMAGE_SUFFIXES,
    MAX_DEVICE_INDEX,
    CapturedFrame,
    CaptureFactory,
    DeviceSource,
    Dropped,
    ImageSource,
    ProgressBar,
    Source,
    SourceError,
    SourceStats,
    VideoSource,
    WatchSummary,
    device_frame,
    fit_frame,
    list_images,
    natural_key,
    open_source,
    parse_size,
    read_image_file,
    watch,
)
from .files import ImageFileError, read_image  # noqa: F401
