"""The simulated camera's photometric response: object brightness to grabber reading (Table 4.1).

The thesis measured its Pulnix TM-450 camera and Matrox grabber by closing the lens half a stop
at a time (§4.1): the k-th half stop lets in O = 255·2^(−k/2) and gave the readings of Table 4.1.
The simulator uses the smooth monotone curve through those rows.
"""

from __future__ import annotations

import numpy as np

from .._pchip import pchip_eval, pchip_slopes
from .._validate import check_choice

EXPOSURE = 280.0
"""Object brightness O of reflectance 1 under illumination ×1 (a white card of 0.85 gives 238)."""

TABLE_4_1_READINGS = (255, 237, 208, 176, 148, 121, 95, 70, 47, 29, 16, 9)

RESPONSE_TABLE = np.array(
    [[255.0 * 2.0 ** (-k / 2.0), float(r)] for k, r in enumerate(TABLE_4_1_READINGS)]
)
"""Table 4.1 as an (12, 2) array of (object brightness O, 8-bit reading), brightest first.

O = 255·2^(−k/2) for the k-th half stop (eq. 4-2 with the nominal f-numbers 1.4 ... 9.5).
"""
RESPONSE_TABLE.setflags(write=False)


def response(brightness, bits: int = 8) -> np.ndarray:
    """Grabber reading of an object brightness, through the camera response of Table 4.1.

    Between the rows of Table 4.1 the reading is a monotone cubic (PCHIP, Fritsch–Carlson slopes)
    of log10(O); below the dimmest row (O = 5.63, reading 9) it falls linearly to 0 at O = 0;
    above O = 255 it saturates at 255. The result is not quantised and carries no noise.

    Parameters
    ----------
    brightness : array_like of float
        Object brightness O on the scale of Table 4.1 (O = 255 gives reading 255), >= 0.
    bits : {8, 10}
        Reading depth: 8 gives 0..255; 10 gives the same curve scaled by 1023/255 (0..1023).

    Returns
    -------
    ndarray of float64
        Readings, the shape of ``brightness``.

    Examples
    --------
    >>> [round(float(r), 6) for r in response([255.0, 127.5, 0.0, 1000.0])]
    [255.0, 208.0, 0.0, 255.0]
    >>> float(response(255.0, bits=10))
    1023.0
    """
    check_choice(bits, "bits", (8, 10))
    o = np.asarray(brightness, dtype=np.float64)
    return _response(o) * (1.0 if bits == 8 else 1023.0 / 255.0)


def inverse_response(reading, bits: int = 8) -> np.ndarray:
    """Object brightness O that gives ``reading`` (the inverse of :func:`response`).

    Parameters
    ----------
    reading : array_like of float
        Readings, 0..255 (``bits=8``) or 0..1023 (``bits=10``); saturated readings give O = 255.
    bits : {8, 10}
        Reading depth.

    Returns
    -------
    ndarray of float64
        Object brightness, the shape of ``reading``.
    """
    check_choice(bits, "bits", (8, 10))
    r = np.asarray(reading, dtype=np.float64) * (1.0 if bits == 8 else 255.0 / 1023.0)
    return np.interp(r, _DENSE_R, _DENSE_O)


_KNOT_X = np.log10(RESPONSE_TABLE[::-1, 0])
_KNOT_Y = RESPONSE_TABLE[::-1, 1].copy()
_KNOT_D = pchip_slopes(_KNOT_X, _KNOT_Y)
_O_MIN, _R_MIN = RESPONSE_TABLE[-1]
_O_MAX = RESPONSE_TABLE[0, 0]


def _response(o: np.ndarray) -> np.ndarray:
    """8-bit reading of brightness ``o`` (any float dtype), float64, same shape."""
    o = np.asarray(o, dtype=np.float64)
    y = pchip_eval(_KNOT_X, _KNOT_Y, _KNOT_D, np.log10(np.clip(o, _O_MIN, _O_MAX)))
    y = np.where(o < _O_MIN, _R_MIN * np.maximum(o, 0.0) / _O_MIN, y)
    return np.where(o >= _O_MAX, 255.0, y)


_DENSE_O = np.concatenate([[0.0], np.geomspace(_O_MIN / 64, _O_MAX, 4096)])
_DENSE_R = _response(_DENSE_O)


_FAST_STEP = 16.0
_FAST_TABLE = _response(np.arange(0.0, 256.0 + 4.0 / _FAST_STEP, 1.0 / _FAST_STEP)).astype(
    np.float32
)


def fast_response(brightness: np.ndarray) -> np.ndarray:
    """:func:`response` (8-bit) of a float32 image by a table in steps of 1/16, within 0.005."""
    x = np.minimum(brightness * np.float32(_FAST_STEP), np.float32(_FAST_TABLE.size - 2))
    np.maximum(x, 0.0, out=x)
    i = x.astype(np.int32)
    x -= i
    lo = _FAST_TABLE[i]
    return lo + x * (_FAST_TABLE[i + 1] - lo)
