"""The camera's response measured from images of one scene at known apertures (thesis §6.3).

:func:`response_from_series` takes the steps of its Notes: every area's mean reading in every
image, each area's curve checked to rise, the curves slid along log light onto each other, the
combined curve sampled in rows and turned into a log table (see :mod:`.response` for the
result and the constants). :func:`find_flat_areas` chooses the areas when none are given.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import cv2
import numpy as np

from .._pchip import pchip
from .._validate import check_choice, check_image, check_int, check_number
from ..extraction.logtable import LogTable
from ._inputs import check_apertures, check_areas, check_series
from .response import (
    BLEND,
    DARK_READING,
    FINE_STEP,
    SATURATED_FRACTION,
    STOP,
    AreaCurve,
    ResponseCalibration,
)


def response_from_series(
    images: Sequence[np.ndarray],
    apertures: Sequence[float],
    areas: Sequence[tuple[int, int, int, int]] | None = None,
    *,
    bits: int = 8,
    floor: int = 10,
    ceiling: int = 255,
    step: float = 0.5,
    min_reading: float | None = None,
    tolerance: float = 3.0,
    names: Sequence[str] | None = None,
    name: str = "",
) -> ResponseCalibration:
    """Measure the camera response from images of one scene at known apertures (§6.3).

    The light reaching the sensor in image i is L_i ∝ 1 / index_i² (eq. 4-2). Area j, of unknown
    reflectance, gives the samples (log10 L_i + s_j, m_ij) of one response curve R(log10 O),
    where m_ij is its mean reading and s_j its log brightness relative to the reference area.

    Parameters
    ----------
    images : sequence of ndarray, shape (H, W)
        At least 3 gray frames of one scene from one place: uint8 for ``bits=8``, uint16 0..1023
        for ``bits=10``.
    apertures : sequence of float
        The aperture index (f-number) of each image, positive and distinct, e.g. the half stops
        1.4, 1.7, 2, 2.4, ... 9.5 of Table 4.1.
    areas : sequence of (x0, y0, x1, y1) or None
        Constant-brightness areas, pixels, half-open. None finds them with
        :func:`find_flat_areas`.
    bits : {8, 10}
        Grabber depth; the table has 2**bits entries.
    floor, ceiling : int
        Log levels of the dimmest and the brightest row (eq. 4-3; the thesis's 10 and 255).
    step : float
        Spacing of the rows of the combined curve, stops, 0.05..2 (0.5: half stops, Table 4.1).
    min_reading : float or None
        Dimmest reading kept as a row, in the grabber's units. None is the reading of the
        ``floor`` level (10, or 40.1 for 10-bit): the dimmest row then converts to what it reads,
        and the table runs on without a step into the readings under the floor that it leaves
        unchanged (§4.1; Table 4.1 ends at reading 9, a little under).
    tolerance : float
        Disagreement between areas, or departure from a smooth curve, above which a warning is
        given, log gray levels.
    names : sequence of str or None
        Names of the images for messages (file names); None is "image 0", "image 1", ...
    name : str
        Name of the table.

    Returns
    -------
    ResponseCalibration

    Raises
    ------
    TypeError
        An area that is not four integers (the message names it, ``areas[j]``).
    ValueError
        Fewer than 3 images; apertures that do not match the images (count, non-positive, not
        distinct); images of different shapes or of the wrong depth; an area that has no pixels
        or reaches outside the frame, or is saturated in an image (the message names the area
        and the image); a curve that is not monotone (the message says between which images);
        no area with 3 usable readings.

    Notes
    -----
    1. Every area's mean reading in every image; means at or under 2 (8-bit units) are too dark
       and dropped; a saturated area is refused.
    2. Each area's readings must rise strictly with the light.
    3. The areas are slid along log light onto the reference area (the one reading highest) by
       least squares over their overlapping readings: each sample of one area that lies within
       another's reading range gives s_j − s_k = X_k(m_ij) − log10 L_i, where X_k is the other
       area's curve read backwards (a monotone cubic, PCHIP). Areas that overlap no other are
       left out with a warning.
    4. The combined curve is sampled every ``step`` stops down from the brightest sample: at each
       row the mean of the areas covering it (each area's monotone cubic in log light, its weight
       fading over the last half stop of its range); the spread of those areas is the
       disagreement. The last row is where the curve falls to ``min_reading``; it must fall
       strictly all the way there.
    5. The table is :meth:`LogTable.from_response` of the rows: C = A·log10(O) + B with the
       brightest row at ``ceiling`` and the dimmest at ``floor``.

    References
    ----------
    Thesis §6.3 (calibration of the image acquisition system), §4.1 (eq. 4-2, 4-3, Table 4.1),
    §7.1.1 (10-bit grabber).
    """
    check_choice(bits, "bits", (8, 10))
    step = check_number(step, "step", low=0.05, high=2.0)
    tolerance = check_number(tolerance, "tolerance", low=0.0)
    min_reading = _checked_min_reading(min_reading, floor, 2**bits - 1)
    stack, names = check_series(images, bits, names)
    log_light = check_apertures(apertures, len(stack))
    if areas is None:
        areas = find_flat_areas(stack[int(np.argmax(log_light))], bits=bits)
    boxes = check_areas(areas, stack.shape[1:], names[0])
    series = _Series(stack, log_light, boxes, names, apertures)
    return _calibration(series, bits, floor, ceiling, step, min_reading, tolerance, name)


class _Series(NamedTuple):
    """The images of a series, checked: ``stack`` (images, H, W), each image's log light,
    the areas' boxes, and each image's name and aperture for the messages."""

    stack: np.ndarray
    log_light: np.ndarray
    boxes: list
    names: Sequence[str]
    apertures: Sequence[float]


def _calibration(
    series: _Series,
    bits: int,
    floor: int,
    ceiling: int,
    step: float,
    min_reading: float,
    tolerance: float,
    name: str,
) -> ResponseCalibration:
    """:func:`response_from_series` on a checked series (Notes, steps 1-5)."""
    curves, offsets, warnings = _aligned_curves(series, bits)
    x_top, grid = _row_lights(curves, offsets, min_reading, step)
    rows, spread = _combined(curves, offsets, grid)
    light = 255.0 * 10.0 ** (grid - x_top)
    table = LogTable.from_response(
        np.clip(rows, 0, 2**bits - 1), light, floor, ceiling, bits=bits, name=name
    )
    spread_levels = spread * _level_slope(table, rows, light)
    area_curves = _area_results(curves, series.boxes, offsets, x_top)
    warnings += _agreement_warnings(spread, spread_levels, rows, light, tolerance)
    warnings += _smoothness_warnings(
        curves, series.names, series.apertures, table, 2.0 * tolerance, min_reading
    )
    return ResponseCalibration(
        table, light, rows, spread, spread_levels, area_curves, tuple(warnings)
    )


def _checked_min_reading(min_reading: float | None, floor: int, top: int) -> float:
    """``min_reading`` checked, or the reading of the ``floor`` log level when it is None."""
    if min_reading is None:
        return floor * top / 255.0
    return check_number(min_reading, "min_reading", low=0.0, high=top)


def _aligned_curves(series: _Series, bits: int):
    """The areas' curves (Notes, steps 1-3) with their offsets along log light, and the
    warnings for the areas left out; refuses fewer than 3 usable readings."""
    stack, log_light, boxes, names, apertures = series
    top = 2**bits - 1
    means = _area_means(stack, boxes, names, apertures, top)
    curves, warnings = _area_curves(means, boxes, log_light, names, apertures, top / 255.0)
    offsets, dropped = _chain(curves)
    for j in dropped:
        warnings.append(
            f"area {j} {boxes[j]} left out: its readings do not overlap those of the other areas"
        )
    curves = [c for c in curves if c[0] not in dropped]
    if sum(len(c[1]) for c in curves) < 3:
        raise ValueError(
            "too few usable readings: the areas give fewer than 3 readings between the dark "
            "limit and saturation"
        )
    return curves, offsets, warnings


def _area_results(curves, boxes, offsets, x_top: float) -> tuple[AreaCurve, ...]:
    """Each area's readings against the light of the combined curve (255 the brightest)."""
    return tuple(
        AreaCurve(
            boxes[j],
            tuple(int(i) for i in order),
            m.copy(),
            255.0 * 10.0 ** (x + offsets[j] - x_top),
            float(offsets[j] / STOP),
        )
        for j, order, x, m in curves
    )


def _area_curves(means, boxes, log_light, names, apertures, scale: float):
    """Each area's curve (area, image order, log light, mean readings), its dark readings
    dropped and its rise checked (Notes, steps 1-2), and the warnings for the areas left out."""
    warnings: list[str] = []
    curves = []
    for j, box in enumerate(boxes):
        keep = means[:, j] > DARK_READING * scale
        if np.count_nonzero(keep) < 2:
            warnings.append(
                f"area {j} {box} left out: only {np.count_nonzero(keep)} of its readings are "
                f"above {DARK_READING * scale:g}"
            )
            continue
        idx = np.flatnonzero(keep)
        order = idx[np.argsort(log_light[idx])]
        _check_monotone_area(j, box, order, means[order, j], names, apertures)
        curves.append((j, order, log_light[order], means[order, j]))
    if not curves:
        raise ValueError("no area has 2 readings above the dark limit; open the aperture")
    return curves, warnings


def _row_lights(curves, offsets, min_reading: float, step: float) -> tuple[float, np.ndarray]:
    """(log light of the brightest sample, log light of each row): every ``step`` stops down
    to where the combined curve falls to ``min_reading``, which it must do strictly (Notes,
    step 4)."""
    x_top = max(float(c[2][-1] + offsets[c[0]]) for c in curves)
    x_bottom = min(float(c[2][0] + offsets[c[0]]) for c in curves)
    fine = x_top - np.arange(0.0, x_top - x_bottom + 1e-9, FINE_STEP * STOP)
    fine_rows, _ = _combined(curves, offsets, fine)
    below = np.flatnonzero(fine_rows < min_reading)
    _check_monotone_rows(fine_rows[: below[0] if below.size else None], fine - x_top)
    x_end = x_bottom
    if below.size:
        k = int(below[0])
        if k == 0:
            raise ValueError(
                f"every reading is under `min_reading` = {min_reading:g}; open the aperture"
            )
        x_end = float(
            np.interp(min_reading, [fine_rows[k], fine_rows[k - 1]], [fine[k], fine[k - 1]])
        )
    grid = x_top - np.arange(0.0, x_top - x_end + 1e-9, step * STOP)
    if grid[-1] - x_end > 0.1 * step * STOP:
        grid = np.append(grid, x_end)
    else:
        grid[-1] = x_end
    if grid.size < 3:
        raise ValueError(
            f"the response has only {grid.size} rows at or above reading {min_reading:g}; "
            "take more images or lower `min_reading`"
        )
    return x_top, grid


def find_flat_areas(
    image: np.ndarray,
    *,
    count: int = 4,
    size: int | None = None,
    bits: int = 8,
) -> list[tuple[int, int, int, int]]:
    """Find constant-brightness areas of different brightness in a frame (§6.3 step 2).

    A candidate is a square of ``size`` pixels whose readings vary little (its standard deviation
    is within twice the smallest found, or 2 readings in 8-bit units, whichever is more), that is
    not saturated (under 2 % of its pixels at the grabber's maximum) and not dark (mean over 12
    in 8-bit units). The brightest candidate is kept first (§6.3 step 1: the brightest area
    approaches 255), then for each of ``count`` − 1 brightness targets spread evenly in log
    brightness down to the darkest candidate, the candidate nearest to it, at least two sides
    of a square away from those already kept.

    Parameters
    ----------
    image : ndarray, shape (H, W)
        The frame with the most light of the series (uint8, or uint16 for 10-bit).
    count : int
        Areas wanted, 1..16.
    size : int or None
        Side of the squares, pixels; None is min(H, W) // 24 (20 for 512 x 480), at least 5.
    bits : {8, 10}
        Grabber depth.

    Returns
    -------
    list of (x0, y0, x1, y1)
        Brightest first; fewer than ``count`` when the frame has fewer flat places.

    Raises
    ------
    ValueError
        No flat, unsaturated area is found (the frame is textured, blank or saturated).
    """
    check_choice(bits, "bits", (8, 10))
    image = check_image(image, "image", dtypes=(np.uint8,) if bits == 8 else (np.uint16,))
    count = check_int(count, "count", low=1, high=16)
    height, width = image.shape
    size = max(5, min(height, width) // 24) if size is None else check_int(size, "size", low=3)
    if size > min(height, width):
        raise ValueError(f"The parameter `size` = {size} is larger than the image {image.shape}")
    scale = (2**bits - 1) / 255.0
    f = image.astype(np.float32) / np.float32(scale)
    mean = cv2.boxFilter(f, -1, (size, size), borderType=cv2.BORDER_REFLECT)
    square = cv2.boxFilter(f * f, -1, (size, size), borderType=cv2.BORDER_REFLECT)
    std = np.sqrt(np.maximum(square - mean * mean, 0.0))
    half = size // 2
    valid = np.zeros(image.shape, bool)
    valid[half : height - (size - half) + 1, half : width - (size - half) + 1] = True
    top = np.float32(2**bits - 1)
    saturated = cv2.boxFilter((image >= top).astype(np.float32), -1, (size, size))
    valid &= (saturated < SATURATED_FRACTION) & (mean > 12.0)
    if not valid.any():
        raise ValueError(
            "The parameter `image` has no unsaturated area brighter than reading 12 to measure"
        )
    limit = max(2.0, 2.0 * float(std[valid].min()))
    valid &= std <= limit
    ys, xs = np.nonzero(valid)
    levels = np.log10(mean[ys, xs])
    targets = np.linspace(levels.max(), levels.min(), count)
    kept: list[tuple[int, int]] = []
    free = np.ones(ys.size, bool)
    for t in targets:
        if not free.any():
            break
        k = int(np.argmin(np.where(free, np.abs(levels - t), np.inf)))
        y, x = int(ys[k]), int(xs[k])
        kept.append((y, x))
        free &= (np.abs(ys - y) >= 2 * size) | (np.abs(xs - x) >= 2 * size)
    return [(x - half, y - half, x - half + size, y - half + size) for y, x in kept]


def _area_means(stack, boxes, names, apertures, top: int) -> np.ndarray:
    means = np.empty((len(stack), len(boxes)))
    for j, (x0, y0, x1, y1) in enumerate(boxes):
        patch = stack[:, y0:y1, x0:x1].reshape(len(stack), -1)
        saturated = np.count_nonzero(patch >= top, axis=1) / patch.shape[1]
        bad = np.flatnonzero(saturated >= SATURATED_FRACTION)
        if bad.size:
            i = int(bad[0])
            raise ValueError(
                f"area {j} {boxes[j]} is saturated in {names[i]} (aperture {apertures[i]:g}): "
                f"{100 * saturated[i]:.0f}% of its pixels read {top}; close the aperture or "
                "choose a darker area"
            )
        means[:, j] = patch.mean(axis=1)
    return means


def _check_monotone_area(j, box, order, m, names, apertures) -> None:
    fall = np.flatnonzero(np.diff(m) <= 0)
    if fall.size:
        a, b = int(order[fall[0]]), int(order[fall[0] + 1])
        raise ValueError(
            f"area {j} {box} is not monotone: its mean reading {m[fall[0] + 1]:.2f} in {names[b]} "
            f"(aperture {apertures[b]:g}) does not rise above {m[fall[0]]:.2f} in {names[a]} "
            f"(aperture {apertures[a]:g}), which has less light; check the aperture marks and "
            "that the light did not change (§6.3)"
        )


def _check_monotone_rows(rows: np.ndarray, x: np.ndarray) -> None:
    fall = np.flatnonzero(np.diff(rows) >= 0)
    if fall.size:
        k = int(fall[0])
        raise ValueError(
            f"the combined response is not monotone: reading {rows[k + 1]:.2f} at "
            f"{x[k + 1] / STOP:+.2f} stops does not fall below {rows[k]:.2f} at "
            f"{x[k] / STOP:+.2f} stops; the areas' curves do not fit one another"
        )


def _chain(curves) -> tuple[dict[int, float], set[int]]:
    """Log10 offsets of the areas, by least squares over overlapping readings (Notes, step 3)."""
    n = len(curves)
    ref = max(range(n), key=lambda k: curves[k][3][-1])
    linked = {k: {k} for k in range(n)}
    rows, rhs = [np.eye(n)[ref] * 1e3], [0.0]
    for a, (_, _, xa, ma) in enumerate(curves):
        for b, (_, _, xb, mb) in enumerate(curves):
            inside = (ma >= mb[0]) & (ma <= mb[-1])
            if a == b or not inside.any():
                continue
            linked[a].add(b)
            linked[b].add(a)
            d = pchip(mb, xb, ma[inside]) - xa[inside]
            rows.extend(np.tile(np.eye(n)[a] - np.eye(n)[b], (d.size, 1)))
            rhs.extend(d)
    reached, todo = {ref}, [ref]
    while todo:
        for b in linked[todo.pop()] - reached:
            reached.add(b)
            todo.append(b)
    keep = sorted(reached)
    a_mat = np.array(rows)
    inside = ~a_mat[:, [k for k in range(n) if k not in reached]].any(axis=1)
    solution = np.linalg.lstsq(a_mat[inside][:, keep], np.array(rhs)[inside], rcond=None)[0]
    offsets = {curves[k][0]: float(s) for k, s in zip(keep, solution)}
    return offsets, {c[0] for c in curves} - set(offsets)


def _combined(curves, offsets, xq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and spread (max − min) of the areas' readings at log light ``xq``, over the areas
    whose range covers each point (Notes, step 4). An area's weight falls linearly to nothing
    over the last :data:`BLEND` stop of its range, so the mean has no step where one begins."""
    values = np.full((xq.size, len(curves)), np.nan)
    weights = np.zeros((xq.size, len(curves)))
    for n, (j, _, x, m) in enumerate(curves):
        xs = x + offsets[j]
        inside = (xq >= xs[0] - 1e-9) & (xq <= xs[-1] + 1e-9)
        values[inside, n] = pchip(xs, m, xq[inside])
        margin = np.minimum(xq[inside] - xs[0], xs[-1] - xq[inside]) / (BLEND * STOP)
        weights[inside, n] = np.clip(margin, 1e-3, 1.0)
    known = np.isfinite(values)
    count = np.count_nonzero(known, axis=1)
    mean = (np.where(known, values, 0.0) * weights).sum(axis=1) / np.maximum(
        weights.sum(axis=1), 1e-12
    )
    high = np.where(known, values, -np.inf).max(axis=1)
    low = np.where(known, values, np.inf).min(axis=1)
    return mean, np.where(count > 1, high - low, 0.0)


def _level_slope(table: LogTable, rows: np.ndarray, light: np.ndarray) -> np.ndarray:
    """dC/dR at each row, log levels per reading, of eq. 4-3 along the measured curve."""
    a, _ = table.coefficients
    x = np.log10(light)
    return a * np.abs(np.gradient(x, rows))


def _agreement_warnings(spread, spread_levels, rows, light, tolerance) -> list[str]:
    bad = np.flatnonzero(spread_levels > tolerance)
    if not bad.size:
        return []
    k = int(bad[np.argmax(spread_levels[bad])])
    return [
        f"the areas' curves disagree by up to {spread_levels[k]:.1f} log levels "
        f"({spread[k]:.1f} readings) at light {light[k]:.3g} (reading {rows[k]:.0f}); "
        f"{bad.size} of {rows.size} rows are over {tolerance:g} levels: check the aperture "
        "marks (§6.3)"
    ]


def _smoothness_warnings(curves, names, apertures, table, limit, min_reading) -> list[str]:
    """Samples off the smooth curve: each against the monotone cubic through the others."""
    a, _ = table.coefficients
    out = []
    for j, order, x, m in curves:
        if m.size < 5:
            continue
        off = np.zeros(m.size)
        for k in range(1, m.size - 1):
            if m[k - 1] < min_reading:
                continue
            others = np.delete(np.arange(m.size), k)
            predicted = pchip(x[others], m[others], x[k : k + 1])[0]
            slope = (m[k + 1] - m[k - 1]) / (x[k + 1] - x[k - 1])
            off[k] = abs(m[k] - predicted) / slope * a
        k = int(np.argmax(off))
        if off[k] > limit:
            i = int(order[k])
            out.append(
                f"area {j}: the reading {m[k]:.1f} in {names[i]} (aperture {apertures[i]:g}) "
                f"is {off[k]:.1f} log levels off the smooth curve through the other images; "
                "check that aperture setting (§6.3)"
            )
    return out
