"""Camera calibration: the photometric response (thesis §4.1) and the intrinsics."""

from ._calibrate import (  # noqa: F401
    BLEND,
    DARK_READING,
    FINE_STEP,
    SATURATED_FRACTION,
    STOP,
    THESIS_APERTURES,
    AreaCurve,
    DebevecComparison,
    IntrinsicsCalibration,
    ResponseCalibration,
    calibrate_from_corners,
    calibrate_intrinsics,
    compare_with_debevec,
    find_board,
    find_flat_areas,
    load_images,
    relative_light,
    response_from_series,
    response_from_table,
)
