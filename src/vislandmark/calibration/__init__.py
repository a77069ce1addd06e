"""Camera calibration: the photometric response (thesis §6.3, §4.1) and the intrinsics.

Modules: :mod:`~vislandmark.calibration.response` (the response and the log table built from
it; from a written table), :mod:`~vislandmark.calibration.series` (the response from an aperture
series), :mod:`~vislandmark.calibration.debevec` (a
cross-check against OpenCV's Debevec–Malik recovery), :mod:`~vislandmark.calibration.intrinsics`
(focal lengths, principal point and distortion from a chessboard).
"""

from ._inputs import load_images
from .debevec import DebevecComparison, compare_with_debevec
from .intrinsics import (
    IntrinsicsCalibration,
    calibrate_from_corners,
    calibrate_intrinsics,
    find_board,
)
from .response import (
    BLEND,
    DARK_READING,
    FINE_STEP,
    SATURATED_FRACTION,
    STOP,
    THESIS_APERTURES,
    AreaCurve,
    ResponseCalibration,
    relative_light,
    response_from_table,
)
from .series import find_flat_areas, response_from_series

__all__ = [
    "BLEND",
    "DARK_READING",
    "FINE_STEP",
    "SATURATED_FRACTION",
    "STOP",
    "THESIS_APERTURES",
    "AreaCurve",
    "DebevecComparison",
    "IntrinsicsCalibration",
    "ResponseCalibration",
    "calibrate_from_corners",
    "calibrate_intrinsics",
    "compare_with_debevec",
    "find_board",
    "find_flat_areas",
    "load_images",
    "relative_light",
    "response_from_series",
    "response_from_table",
]
