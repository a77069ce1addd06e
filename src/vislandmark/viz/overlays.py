"""Pictures drawn with OpenCV alone: detections on a frame, and the line analysis of thesis
Fig. 6.1 (:func:`line_analysis_image`)."""

from __future__ import annotations

import math

import cv2
import numpy as np

from .._validate import check_image
from ..recognition.recognizer import Recognition
from .analysis import LineAnalysis

COLOURS = [
    (0, 200, 255),
    (80, 220, 80),
    (255, 160, 0),
    (220, 80, 255),
    (0, 80, 255),
    (255, 255, 0),
    (160, 160, 255),
    (0, 255, 160),
]


FONT = cv2.FONT_HERSHEY_SIMPLEX
FONT_SCALE = 0.38


def draw_detections(image: np.ndarray, result: Recognition, *, truth=None) -> np.ndarray:
    """A colour copy of ``image`` with each detection's box, centre and name drawn.

    Labels stay inside the image and do not overlap one another; known centres are white
    crosses outlined in black (visible on any background); a legend in a corner names each
    target's colour and the truth mark.

    Parameters
    ----------
    image : ndarray, shape (H, W)
        The frame (uint8; a uint16 frame is scaled to 8 bits for display).
    result : Recognition
        From :meth:`~vislandmark.Recognizer.recognize` on that frame.
    truth : sequence of (name, (u, v)), optional
        Known centres, pixels.

    Returns
    -------
    ndarray of uint8, shape (H, W, 3)
        BGR image.
    """
    image = check_image(image, "image")
    gray = image if image.dtype == np.uint8 else (image >> 2).astype(np.uint8)
    canvas = cv2.cvtColor(gray, cv2.COLOR_GRAY2BGR)
    names = sorted({d.target for d in result.detections})
    colour_of = {name: COLOURS[k % len(COLOURS)] for k, name in enumerate(names)}
    taken: list[tuple[int, int, int, int]] = []
    for det in result.detections:
        colour = colour_of[det.target]
        x0, y0, x1, y1 = (int(round(v)) for v in det.box)
        cv2.rectangle(canvas, (x0, y0), (x1, y1), colour, 1)
        u, v = (int(round(c)) for c in det.center)
        cv2.drawMarker(canvas, (u, v), colour, cv2.MARKER_CROSS, 9, 1)
        _label(canvas, det.target, (x0, y0, x1, y1), colour, taken)
    for _, (u, v) in truth or ():
        _truth_mark(canvas, (int(round(u)), int(round(v))))
    entries = [(name, colour_of[name], "box") for name in names]
    if truth:
        entries.append(("truth centre", (255, 255, 255), "truth"))
    _legend(canvas, entries, taken)
    return canvas


def _label(canvas, text: str, box, colour, taken: list) -> None:
    """``text`` on a dark plate above the box (or below, or moved down) inside the image,
    clear of the rectangles in ``taken`` (which it joins)."""
    height, width = canvas.shape[:2]
    (tw, th), base = cv2.getTextSize(text, FONT, FONT_SCALE, 1)
    w, h = tw + 4, th + base + 3
    x0, y0, x1, y1 = box
    left = int(min(max(x0, 0), max(width - w, 0)))
    tries = [y0 - h - 1, y1 + 2] + [y1 + 2 + k * (h + 1) for k in range(1, 40)]
    tries += [y0 - h - 1 - k * (h + 1) for k in range(1, 40)]
    for top in tries:
        top = int(min(max(top, 0), max(height - h, 0)))
        rect = (left, top, left + w, top + h)
        if not any(_overlap(rect, r) for r in taken):
            break
    taken.append(rect)
    cv2.rectangle(canvas, rect[:2], (rect[2] - 1, rect[3] - 1), (0, 0, 0), -1)
    cv2.putText(canvas, text, (left + 2, top + th + 1), FONT, FONT_SCALE, colour, 1, cv2.LINE_AA)


def _overlap(a, b) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def _truth_mark(canvas, at: tuple[int, int]) -> None:
    """A white diagonal cross outlined in black."""
    cv2.drawMarker(canvas, at, (0, 0, 0), cv2.MARKER_TILTED_CROSS, 9, 3)
    cv2.drawMarker(canvas, at, (255, 255, 255), cv2.MARKER_TILTED_CROSS, 7, 1)


def _legend(canvas, entries, taken: list) -> None:
    """A legend of (text, colour, kind) on a dark plate, in the corner that covers the fewest
    labels (top right first)."""
    if not entries:
        return
    height, width = canvas.shape[:2]
    sizes = [cv2.getTextSize(t, FONT, FONT_SCALE, 1) for t, _, _ in entries]
    row = max(th + base for (_, th), base in sizes) + 4
    w = min(width, max(tw for (tw, _), _ in sizes) + 26)
    h = min(height, row * len(entries) + 4)
    corners = [(width - w, 0), (0, 0), (width - w, height - h), (0, height - h)]
    left, top = min(
        corners, key=lambda c: sum(_overlap((c[0], c[1], c[0] + w, c[1] + h), r) for r in taken)
    )
    cv2.rectangle(canvas, (left, top), (left + w - 1, top + h - 1), (0, 0, 0), -1)
    for k, (text, colour, kind) in enumerate(entries):
        y = top + 2 + k * row + row // 2
        if kind == "truth":
            _truth_mark(canvas, (left + 10, y))
        else:
            cv2.rectangle(canvas, (left + 5, y - 4), (left + 15, y + 4), colour, 1)
        cv2.putText(canvas, text, (left + 21, y + 4), FONT, FONT_SCALE, colour, 1, cv2.LINE_AA)


def line_analysis_image(
    analysis: LineAnalysis, *, width: int = 768, panel_height: int = 150
) -> np.ndarray:
    """Thesis Fig. 6.1 drawn with OpenCV: profile, differential with threshold, edge contrasts.

    Each panel has its axis with ticks and units (log gray levels against the pixel along the
    line) and a legend.

    Returns
    -------
    ndarray of uint8, shape (3 * panel_height + 30, width, 3)
        BGR image, white background.
    """
    n = analysis.profile.shape[0]
    left, right = 52, width - 10
    xs = np.linspace(left, right, n)
    canvas = np.full((3 * panel_height + 30, width, 3), 255, np.uint8)
    black, grey = (0, 0, 0), (150, 150, 150)
    kind = "row" if analysis.axis == "rows" else "column"

    def text(t, at, colour=black, scale=0.36):
        cv2.putText(canvas, t, at, FONT, scale, colour, 1, cv2.LINE_AA)

    def panel(k: int, low: float, high: float, title: str, ticks, legend):
        top, bottom = k * panel_height + 20, (k + 1) * panel_height - 6

        def to_y(values):
            return bottom - (np.asarray(values, float) - low) / (high - low) * (bottom - top)

        cv2.rectangle(canvas, (left, top), (right, bottom), grey, 1)
        text(title, (left, top - 6), scale=0.4)
        for t in ticks:
            y = int(to_y(t))
            cv2.line(canvas, (left - 4, y), (left, y), black, 1)
            label = f"{t:g}"
            (tw, _), _ = cv2.getTextSize(label, FONT, 0.34, 1)
            text(label, (left - 6 - tw, y + 4), scale=0.34)
        x = right - 6
        for label, colour in reversed(legend):
            (tw, _), _ = cv2.getTextSize(label, FONT, 0.34, 1)
            x -= tw + 22
            cv2.line(canvas, (x, top - 10), (x + 14, top - 10), colour, 2)
            text(label, (x + 17, top - 6), colour, 0.34)
        return to_y, bottom

    to_y, _ = panel(
        0,
        0,
        255,
        f"log gray level (0-255), {kind} {analysis.index}",
        (0, 128, 255),
        [("profile", black)],
    )
    points = np.stack([xs, to_y(analysis.profile)], 1).astype(np.int32)
    cv2.polylines(canvas, [points], False, black, 1)
    to_y, _ = panel(
        1,
        -255,
        255,
        "differential G(x) = I(x+1) - I(x-1), log levels",
        (-255, -analysis.threshold, 0, analysis.threshold, 255),
        [("G(x)", (160, 0, 0)), (f"threshold +-{analysis.threshold}", (0, 0, 255))],
    )
    points = np.stack([xs, to_y(analysis.gradient)], 1).astype(np.int32)
    cv2.polylines(canvas, [points], False, (160, 0, 0), 1)
    for t in (analysis.threshold, -analysis.threshold):
        y = int(to_y(t))
        cv2.line(canvas, (left, y), (right, y), (0, 0, 255), 1)
    to_y, bottom = panel(
        2,
        0,
        255,
        "edge contrast (high - low), log levels",
        (0, 128, 255),
        [("rising edge", (0, 140, 0)), ("falling edge", (0, 0, 200))],
    )
    for pos, c, d in zip(analysis.edges.pos, analysis.edges.contrast, analysis.edges.direction):
        x = int(xs[pos])
        cv2.line(canvas, (x, bottom), (x, int(to_y(c))), (0, 140, 0) if d > 0 else (0, 0, 200), 2)
    step = max(1, int(10 ** math.floor(math.log10(max(n, 2) / 2))))
    if n / step > 12:
        step *= 5 if n / step > 30 else 2
    for t in range(0, n, step):
        x = int(xs[t])
        cv2.line(canvas, (x, bottom), (x, bottom + 4), black, 1)
        label = str(t)
        (tw, _), _ = cv2.getTextSize(label, FONT, 0.34, 1)
        text(label, (x - tw // 2, bottom + 15), scale=0.34)
    text(f"pixel along {kind} {analysis.index}", (width // 2 - 60, bottom + 29), scale=0.38)
    return canvas
