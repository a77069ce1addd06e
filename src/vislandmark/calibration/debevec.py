"""A cross-check of the measured response against OpenCV's Debevec–Malik recovery."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from .._pchip import pchip
from .._validate import check_int, check_number
from ._inputs import check_apertures, check_series
from .response import ResponseCalibration
from .series import response_from_series


@dataclass(frozen=True, eq=False)
class DebevecComparison:
    """Two recovered responses on one axis: log relative light against 8-bit reading.

    Attributes
    ----------
    readings : ndarray of int, shape (K,)
        8-bit readings compared: from the dimmest to the brightest row of the series response.
    ours : ndarray of float, shape (K,)
        log10 relative light of each reading by :func:`response_from_series`, zero at
        ``reference``.
    debevec : ndarray of float, shape (K,)
        The same by ``cv2.createCalibrateDebevec``, zero at ``reference``.
    reference : int
        The reading where both are normalised to 0 (the middle of the compared range).
    difference_levels : ndarray of float, shape (K,)
        (ours − debevec) in log gray levels: times A of eq. 4-3.
    """

    readings: np.ndarray
    ours: np.ndarray
    debevec: np.ndarray
    reference: int
    difference_levels: np.ndarray

    @property
    def max_difference(self) -> float:
        """Largest |difference|, log gray levels."""
        return float(np.abs(self.difference_levels).max())


def compare_with_debevec(
    images: Sequence[np.ndarray],
    apertures: Sequence[float],
    result: ResponseCalibration | None = None,
    *,
    samples: int = 400,
    smoothness: float = 10.0,
    **kwargs,
) -> DebevecComparison:
    """Recover the response with OpenCV's Debevec–Malik method and set it beside ours.

    ``cv2.createCalibrateDebevec`` solves for g(z) = ln(light) of every 8-bit reading z from
    pixels seen at several exposures, exposure time ∝ 1 / index² here, with a smoothness penalty
    on g''. It wants 8-bit three-channel images: 10-bit frames are scaled to 8 bits and gray is
    replicated.

    Parameters
    ----------
    images, apertures
        As :func:`response_from_series`.
    result : ResponseCalibration or None
        Our response of the same series; None computes it with ``kwargs``.
    samples : int
        Pixels Debevec's solver samples (on a regular grid), 50..5000.
    smoothness : float
        Its lambda, the weight of the smoothness term.
    **kwargs
        Passed to :func:`response_from_series` when ``result`` is None.

    Returns
    -------
    DebevecComparison
        Both responses as log10 relative light against reading, normalised to 0 at the middle
        reading of our curve's range, over the readings from our dimmest to our brightest row.
    """
    samples = check_int(samples, "samples", low=50, high=5000)
    smoothness = check_number(smoothness, "smoothness", low=0.0)
    if result is None:
        result = response_from_series(images, apertures, **kwargs)
    bits = result.table.bits
    stack, _ = check_series(images, bits, None)
    log_light = check_apertures(apertures, len(stack))
    if bits == 10:
        stack = np.rint(stack.astype(np.float32) * np.float32(255.0 / 1023.0)).astype(np.uint8)
    colour = [cv2.merge([im, im, im]) for im in stack]
    times = (10.0**log_light).astype(np.float32)
    calib = cv2.createCalibrateDebevec(samples=samples, lambda_=smoothness, random=False)
    crf = calib.process(colour, times)
    g = np.log10(np.maximum(crf[:, 0, 0].astype(float), 1e-30))

    scale = 255.0 / (2**bits - 1)
    r8 = result.readings[::-1] * scale
    x8 = np.log10(result.light[::-1])
    lo, hi = int(math.ceil(r8[0] - 1e-3)), int(math.floor(r8[-1] + 1e-3))
    readings = np.arange(lo, hi + 1)
    ours = pchip(r8, x8, readings.astype(float))
    reference = (lo + hi) // 2
    ours = ours - pchip(r8, x8, np.array([float(reference)]))[0]
    theirs = g[readings] - g[reference]
    diff = (ours - theirs) * result.table.coefficients[0]
    return DebevecComparison(readings, ours, theirs, reference, diff)
