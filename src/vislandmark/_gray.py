"""Colour frames to gray: the one conversion, for every layer that reads or takes frames.

The sources decode colour files, camera modes and bag messages with it, calibration its
chessboard photographs, and a caller a colour frame before :meth:`LogTable.apply
<vislandmark.extraction.logtable.LogTable.apply>`, which refuses colour.
"""

from __future__ import annotations

import cv2
import numpy as np

from ._validate import check_image


def to_gray(image: np.ndarray) -> np.ndarray:
    """Convert a BGR or BGRA colour image to gray (``cv2.cvtColor``); a gray image passes as is.

    This is the documented conversion for colour input: the luma of ITU-R BT.601, as OpenCV
    computes it. Gray (2-D) uint8 or uint16 images are returned unchanged.
    """
    if isinstance(image, np.ndarray) and image.ndim == 3 and image.shape[2] in (3, 4):
        if image.dtype not in (np.uint8, np.uint16):
            raise TypeError(
                f"The parameter `image` must have dtype uint8 or uint16, got {image.dtype.name}"
            )
        code = cv2.COLOR_BGR2GRAY if image.shape[2] == 3 else cv2.COLOR_BGRA2GRAY
        return cv2.cvtColor(np.ascontiguousarray(image), code)
    return check_image(image, "image")
