"""Frames drawn for the recognition tests, independent of the simulator.

A mark is a list of rectangles (x0, y0, x1, y1 in metres on the mark face, origin at its centre,
y down) with reflectances, painted in order on a wall. It is drawn front-on at a distance with the
thesis camera's focal lengths, optionally slanted (the wall turned about the vertical axis),
converted to readings through the inverse of the Table 4.1 response, blurred as the thesis's
camera blurs (edges over 5 pixels across rows and 3 down columns), with noise, then quantised.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

FX, FY = 256 / math.tan(math.radians(15.4)), 240 / math.tan(math.radians(11.65))
EXPOSURE = 280.0
TABLE_4_1_READINGS = np.array([255, 237, 208, 176, 148, 121, 95, 70, 47, 29, 16, 9], float)
TABLE_4_1_LOG_O = np.log10(255 * 2.0 ** (-np.arange(12) / 2))

S = 0.0508
MARKS = {
    "gray-squares": [
        ((-0.0762, -0.0762, 0.0762, 0.0762), 0.85),
        ((-S, -S, 0, 0), 0.08),
        ((0, -S, S, 0), 0.26),
        ((-S, 0, 0, S), 0.50),
        ((0, 0, S, S), 0.14),
    ],
    "switch-plate": [
        ((-0.035, -0.0575, 0.035, 0.0575), 0.80),
        ((-0.012, -0.018, 0.012, 0.018), 0.10),
    ],
    "outlet": [
        ((-0.08, -0.05, 0.08, 0.05), 0.80),
        ((-0.053, -0.022, -0.017, 0.022), 0.08),
        ((0.017, -0.022, 0.053, 0.022), 0.08),
    ],
    "machine-label": [
        ((-0.15, -0.1, 0.15, 0.1), 0.12),
        ((-0.05, -0.03, 0.05, 0.03), 0.85),
        ((-0.03, -0.0125, -0.005, 0.0125), 0.08),
    ],
    "blackboard": [((-0.6, -0.45, 0.6, 0.45), 0.20), ((-0.56, -0.41, 0.56, 0.41), 0.06)],
    "wang-two-bar": [
        ((-0.0635, -0.089, 0.0635, 0.089), 0.85),
        ((-0.0381, -0.076, -0.0127, 0.076), 0.08),
        ((0.0127, -0.076, 0.0381, 0.076), 0.08),
    ],
}
FEATURES = {  # target -> (mark, region of the horizontal feature on the mark face)
    "gray-squares-a": ("gray-squares", (-S, -S, S, 0)),
    "gray-squares-b": ("gray-squares", (0, 0, S, S)),
    "switch-plate": ("switch-plate", (-0.035, -0.018, 0.035, 0.018)),
    "outlet": ("outlet", (-0.08, -0.022, 0.08, 0.022)),
    "machine-label": ("machine-label", (-0.05, -0.0125, 0.05, 0.0125)),
    "blackboard-corner": ("blackboard", (-0.6, -0.41, -0.56, 0.41)),
    "wang-two-bar": ("wang-two-bar", (-0.0381, -0.076, 0.0381, 0.076)),
}


def reading_of(brightness: np.ndarray) -> np.ndarray:
    """Grabber reading of object brightness O: the inverse of Table 4.1, saturating at 255."""
    log_o = np.log10(np.maximum(brightness, 1e-6))
    r = np.interp(log_o, TABLE_4_1_LOG_O[::-1], TABLE_4_1_READINGS[::-1])
    dim = brightness < 255 * 2.0**-5.5
    return np.where(dim, brightness / (255 * 2.0**-5.5) * 9.0, r)


def draw(
    mark,
    distance,
    *,
    illumination=1.0,
    slant=0.0,
    noise=1.0,
    seed=0,
    wall=0.22,
    shape=(480, 512),
    center=(255.5, 239.5),
    rotate=0,
    extra=(),
):
    """Draw a mark; return (frame, truth box, truth centre) of the mark's feature region.

    ``mark`` is a key of MARKS or a list of rectangles; ``slant`` turns the wall about the
    vertical axis by that many degrees; ``rotate`` turns the mark face by multiples of 90
    degrees clockwise; ``extra`` rectangles are painted after the mark.
    """
    rects = (MARKS[mark] if isinstance(mark, str) else list(mark)) + list(extra)
    half = max((max(abs(v) for v in rect) for rect, _ in rects), default=0.05) + 0.02
    scale = 4 * FX / distance
    size = int(math.ceil(2 * half * scale))
    texture = np.full((size, size), wall, np.float32)
    for (x0, y0, x1, y1), refl in rects:
        c = [int(round((v + half) * scale)) for v in (x0, y0, x1, y1)]
        texture[c[1] : c[3], c[0] : c[2]] = refl
    texture = np.rot90(texture, -rotate % 4).copy()
    edge = size / scale / 2
    plane = np.array([[-edge, -edge], [edge, -edge], [edge, edge], [-edge, edge]])
    corners_px = np.array([[0, 0], [size, 0], [size, size], [0, size]], np.float32) - 0.5
    image_pts = np.array([_project(x, y, distance, slant, center) for x, y in plane], np.float32)
    homography = cv2.getPerspectiveTransform(corners_px, image_pts)
    down = cv2.resize(texture, None, fx=0.25, fy=0.25, interpolation=cv2.INTER_AREA)
    homography = homography @ np.array([[4.0, 0, 1.5], [0, 4.0, 1.5], [0, 0, 1]])
    refl = cv2.warpPerspective(
        down, homography, (shape[1], shape[0]), flags=cv2.INTER_LINEAR, borderValue=wall
    )
    reading = reading_of(EXPOSURE * refl * illumination)
    reading = cv2.GaussianBlur(reading.astype(np.float32), (5, 3), sigmaX=0.8, sigmaY=0.5)
    rng = np.random.default_rng(seed)
    reading = reading + rng.normal(0.0, noise, reading.shape)
    frame = np.clip(np.round(reading), 0, 255).astype(np.uint8)
    return frame


def feature_truth(target, distance, *, slant=0.0, center=(255.5, 239.5)):
    """Box (x0, y0, x1, y1) and centre (u, v) of a target's feature region, pixels.

    The box spans the projected region's columns and the rows that cross it whole (under a
    slant the region is a trapezoid; a row scan finds the feature only on the rows it spans).
    """
    _, (x0, y0, x1, y1) = FEATURES[target]
    tl, tr, br, bl = (
        _project(x, y, distance, slant, center) for x, y in [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
    )
    u, v = _project((x0 + x1) / 2, (y0 + y1) / 2, distance, slant, center)
    box = (min(tl[0], bl[0]), max(tl[1], tr[1]), max(tr[0], br[0]), min(bl[1], br[1]))
    return box, (u, v)


def _project(x, y, distance, slant, center):
    """Pixel of a point (x right, y down) on a wall at ``distance``, turned by ``slant``°."""
    a = math.radians(slant)
    depth = distance + x * math.sin(a)
    return center[0] + FX * x * math.cos(a) / depth, center[1] + FY * y / depth
