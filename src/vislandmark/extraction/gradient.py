"""Differentiation and thresholding along rows (thesis §4.2.1, eq. 4-4).

G(x) = I(x+1) − I(x−1) on the log image; the pixels with |G| > threshold are the candidate edge
pixels. Columns are handled by :func:`vislandmark.edges.extract_edges`, which transposes.
"""

from __future__ import annotations

import cv2
import numpy as np

from .._validate import check_image, check_int


def threshold_gradient(log: np.ndarray, threshold: int = 40) -> tuple[np.ndarray, ...]:
    """Pixels of each row whose central difference exceeds ``threshold`` in magnitude.

    Parameters
    ----------
    log : ndarray of uint8, shape (H, W)
        Log image (a view with row strides is fine).
    threshold : int
        |G| must be strictly greater than this, in log gray levels (thesis: 40, Fig. 3.5).

    Returns
    -------
    row, x, sign : ndarray of int32, int32, int8, shape (N,)
        Row and column of every pixel with |G(x)| > threshold, sorted by (row, x), and the sign
        of G there (+1 dark to bright along the row, −1 bright to dark). Only 1 <= x <= W − 2
        has a central difference.

    Examples
    --------
    >>> import numpy as np
    >>> row = np.array([[10, 10, 10, 100, 100, 100]], dtype=np.uint8)
    >>> [a.tolist() for a in threshold_gradient(row, 40)]
    [[0, 0], [2, 3], [1, 1]]
    """
    log = check_image(log, "log", dtypes=(np.uint8,))
    threshold = check_int(threshold, "threshold", low=0, high=254)
    empty = (np.empty(0, np.int32), np.empty(0, np.int32), np.empty(0, np.int8))
    if log.shape[1] < 3:
        return empty
    points = cv2.findNonZero(threshold_mask(log, threshold))
    if points is None:
        return empty
    points = points.reshape(-1, 2)
    row = np.ascontiguousarray(points[:, 1])
    xg = np.ascontiguousarray(points[:, 0])
    pixels = np.ascontiguousarray(log)
    at = row.astype(np.intp) * pixels.shape[1] + xg
    flat = pixels.ravel()
    sign = np.where(flat.take(at + 2) > flat.take(at), 1, -1).astype(np.int8)
    x = xg + 1
    return row, x, sign


def threshold_mask(log: np.ndarray, threshold: int) -> np.ndarray:
    """255 where |G(x)| > ``threshold``, else 0: shape (H, W − 2), column j for pixel x = j + 1.

    ``log`` is an already checked uint8 image at least 3 pixels wide; the mask is C-contiguous.
    """
    after, before = log[:, 2:], log[:, :-2]
    return cv2.threshold(cv2.absdiff(after, before), threshold, 255, cv2.THRESH_BINARY)[1]


def central_difference(log: np.ndarray) -> np.ndarray:
    """G(x) = I(x+1) − I(x−1) along each row as int16, 0 in the first and last column (eq. 4-4).

    Examples
    --------
    >>> import numpy as np
    >>> central_difference(np.array([[10, 10, 60, 90, 90]], dtype=np.uint8)).tolist()
    [[0, 50, 80, 30, 0]]
    """
    log = check_image(log, "log", dtypes=(np.uint8,))
    g = np.zeros(log.shape, np.int16)
    if log.shape[1] >= 3:
        g[:, 1:-1] = log[:, 2:].astype(np.int16) - log[:, :-2]
    return g
