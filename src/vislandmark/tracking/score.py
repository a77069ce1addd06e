"""What an association scores: a detection paired with a mark against its being false, and a
mark in view that no detection pairs (the one likelihood of the joint search and the births).

Against the hypothesis that every detection is false (a Poisson clutter of ``false_rate`` a
frame, spread uniformly over the image's angles), pairing detection i with mark k adds

    log pd_k - log(1 - pd_k) - log lambda_rows - 0.5 (log det R + rows log 2 pi) - 0.5 d2

where pd_k is the mark's chance of being detected (at least :data:`DETECT_FLOOR` once it is
paired), lambda_rows the clutter's density in the measurement's space (per radian of bearing,
per radian of elevation when there is one, and per metre of range, uniform up to the visible
range, when one is measured: ``rows`` = 1 to 3), R the pairing's
measurement covariance and d2 its squared Mahalanobis distance; every mark in view adds
log(1 - pd_k) whether paired or not (:func:`miss_score`).
"""

from __future__ import annotations

import math

import numpy as np

LOG_2PI = math.log(2 * math.pi)

DETECT_FLOOR = 0.05
"""The least chance of detection a paired mark is credited with (one at the image's edge or
beyond the visible range was detected after all)."""


def false_log_density(camera, false_rate: float, range_span: float) -> np.ndarray:
    """log of the clutter's density, indexed [angle rows, range rows]: the angle rows [unused,
    per radian of bearing, per square radian of bearing and elevation] (``camera.fov`` in
    radians), and then per metre of range (uniform over ``range_span`` metres) or not."""
    hfov, vfov = camera.fov
    angles = np.array([0.0, math.log(false_rate / hfov), math.log(false_rate / (hfov * vfov))])
    return np.column_stack([angles, angles - math.log(range_span)])


def pairing_gain(pd, rows, logdet_r, log_false: np.ndarray, ranged=0):
    """What pairing a detection with a mark adds to the score, before its Mahalanobis term
    (-0.5 d2, which the caller adds where it knows it).

    Parameters
    ----------
    pd : ndarray
        The mark's chance of detection, in [0, 1).
    rows : ndarray of int
        The measurement's rows: a bearing, and an elevation and a range where measured.
    logdet_r : ndarray
        log det of its measurement covariance (rad^2, m^2 for a range).
    log_false : ndarray, shape (3, 2)
        :func:`false_log_density`.
    ranged : ndarray of int
        1 where the rows hold a range.
    """
    rows = np.asarray(rows)
    ranged = np.asarray(ranged)
    return (
        np.log(np.maximum(pd, DETECT_FLOOR))
        - np.log1p(-pd)
        - log_false[rows - ranged, ranged]
        - 0.5 * logdet_r
        - 0.5 * rows * LOG_2PI
    )


def miss_score(pd, axis=-1):
    """The score of the marks in view before any is paired: sum log(1 - pd) over ``axis``."""
    return np.log1p(-np.asarray(pd)).sum(axis=axis)
