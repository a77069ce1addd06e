"""Pictures for operators: detections drawn on a frame, and the line analysis of thesis Fig. 6.1.

The line analysis shows one scanned line in three panels, as the thesis's display did: the log
gray profile, the differential profile with the threshold, and the log difference of the edges
that pass it. :func:`line_analysis_image` draws it with OpenCV alone; :func:`plot_line` draws
it on a matplotlib axis (``pip install vislandmark[plot]``).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ._validate import check_choice, check_image, check_int
from .edges import Edges, extract_edges
from .gradient import central_difference
from .logtable import LogTable
from .recognizer import Recognition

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


@dataclass(frozen=True, eq=False)
class LineAnalysis:
    """One line of a frame through the extraction stages (thesis Fig. 5.3, Fig. 6.1).

    Attributes
    ----------
    axis : {"rows", "cols"}
        Whether ``index`` is a row or a column.
    index : int
        The line.
    profile : ndarray of uint8
        Log gray levels along the line.
    gradient : ndarray of int16
        G(x) = I(x+1) − I(x−1) (eq. 4-4), 0 at both ends.
    edges : Edges
        The edges on the line that pass the thresholds.
    threshold, min_contrast : float
        The thresholds used.
    """

    axis: str
    index: int
    profile: np.ndarray
    gradient: np.ndarray
    edges: Edges
    threshold: int
    min_contrast: float


def analyse_line(
    frame: np.ndarray,
    index: int,
    *,
    axis: str = "rows",
    table: LogTable | None = None,
    threshold: int = 40,
    min_contrast: float = 20,
) -> LineAnalysis:
    """Take one row (or column) of a frame through the log table and the edge stages.

    Parameters
    ----------
    frame : ndarray, shape (H, W)
        Grabber readings (uint8, or uint16 with a 10-bit table).
    index : int
        Row (``axis="rows"``) or column (``axis="cols"``) to analyse.
    table : LogTable, optional
        The thesis's table by default.
    threshold, min_contrast : float
        As :func:`~vislandmark.edges.extract_edges`.
    """
    check_choice(axis, "axis", ("rows", "cols"))
    table = table if table is not None else LogTable.thesis()
    log = table.apply(frame)
    count = log.shape[0] if axis == "rows" else log.shape[1]
    index = check_int(index, "row" if axis == "rows" else "col", low=0, high=count - 1)
    roi = (
        (0, index, log.shape[1], index + 1)
        if axis == "rows"
        else (index, 0, index + 1, log.shape[0])
    )
    edges = extract_edges(log, axis, threshold, min_contrast, roi=roi)
    profile = log[index] if axis == "rows" else log[:, index]
    gradient = central_difference(profile[None, :].copy())[0]
    return LineAnalysis(axis, index, profile.copy(), gradient, edges, threshold, min_contrast)


def draw_detections(image: np.ndarray, result: Recognition, *, truth=None) -> np.ndarray:
    """A colour copy of ``image`` with each detection's box, centre and name drawn.

    Parameters
    ----------
    image : ndarray, shape (H, W)
        The frame (uint8; a uint16 frame is scaled to 8 bits for display).
    result : Recognition
        From :meth:`~vislandmark.Recognizer.recognize` on that frame.
    truth : sequence of (name, (u, v)), optional
        Known centres, drawn as small white crosses.

    Returns
    -------
    ndarray of uint8, shape (H, W, 3)
        BGR image.
    """
    image = check_image(image, "image")
    gray = image if image.dtype == np.uint8 else (image >> 2).astype(np.uint8)
    canvas = cv2.cvtColor(gray, cv2.COLOR_GRAY2BGR)
    names = sorted({d.target for d in result.detections})
    for det in result.detections:
        colour = COLOURS[names.index(det.target) % len(COLOURS)]
        x0, y0, x1, y1 = (int(round(v)) for v in det.box)
        cv2.rectangle(canvas, (x0, y0), (x1, y1), colour, 1)
        u, v = (int(round(c)) for c in det.center)
        cv2.drawMarker(canvas, (u, v), colour, cv2.MARKER_CROSS, 9, 1)
        cv2.putText(
            canvas,
            det.target,
            (x0, max(10, y0 - 4)),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.35,
            colour,
            1,
            cv2.LINE_AA,
        )
    for _, (u, v) in truth or ():
        cv2.drawMarker(
            canvas, (int(round(u)), int(round(v))), (255, 255, 255), cv2.MARKER_TILTED_CROSS, 5, 1
        )
    return canvas


def line_analysis_image(
    analysis: LineAnalysis, *, width: int = 768, panel_height: int = 150
) -> np.ndarray:
    """Thesis Fig. 6.1 drawn with OpenCV: profile, differential with threshold, edge contrasts.

    Returns
    -------
    ndarray of uint8, shape (3 * panel_height, width, 3)
        BGR image, white background.
    """
    n = analysis.profile.shape[0]
    xs = np.linspace(40, width - 10, n)
    canvas = np.full((3 * panel_height, width, 3), 255, np.uint8)

    def panel(k: int, values: np.ndarray, low: float, high: float, colour, title: str):
        top, bottom = k * panel_height + 18, (k + 1) * panel_height - 8
        ys = bottom - (values - low) / (high - low) * (bottom - top)
        cv2.rectangle(canvas, (40, top), (width - 10, bottom), (200, 200, 200), 1)
        cv2.putText(
            canvas, title, (44, top - 5), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1, cv2.LINE_AA
        )
        return ys, top, bottom

    ys, _, _ = panel(
        0,
        analysis.profile.astype(float),
        0,
        255,
        None,
        f"log gray level, {analysis.axis[:-1]} {analysis.index}",
    )
    cv2.polylines(canvas, [np.stack([xs, ys], 1).astype(np.int32)], False, (0, 0, 0), 1)
    g = analysis.gradient.astype(float)
    ys, top, bottom = panel(
        1, g, -255, 255, None, f"differential G(x), threshold +-{analysis.threshold}"
    )
    cv2.polylines(canvas, [np.stack([xs, ys], 1).astype(np.int32)], False, (160, 0, 0), 1)
    for t in (analysis.threshold, -analysis.threshold):
        y = int(bottom - (t + 255) / 510 * (bottom - top))
        cv2.line(canvas, (40, y), (width - 10, y), (0, 0, 255), 1)
    _, top, bottom = panel(2, np.zeros(1), 0, 255, None, "log difference of edge intensity")
    for pos, c, d in zip(analysis.edges.pos, analysis.edges.contrast, analysis.edges.direction):
        x = int(xs[pos])
        y = int(bottom - c / 255 * (bottom - top))
        cv2.line(canvas, (x, bottom), (x, y), (0, 140, 0) if d > 0 else (0, 0, 200), 2)
    return canvas


def plot_line(
    image: np.ndarray,
    row: int,
    ax=None,
    *,
    axis: str = "rows",
    table: LogTable | None = None,
    threshold: int = 40,
    min_contrast: float = 20,
):
    """Thesis Fig. 6.1 on matplotlib axes: three panels for one line of ``image``.

    Parameters
    ----------
    image : ndarray, shape (H, W)
        The frame.
    row : int
        The line (a row, or a column with ``axis="cols"``).
    ax : sequence of three matplotlib Axes, optional
        Where to draw; a new figure with three stacked axes by default.

    Returns
    -------
    sequence of matplotlib Axes

    Raises
    ------
    ImportError
        matplotlib is not installed (``pip install vislandmark[plot]``).
    """
    plt = require_matplotlib()
    analysis = analyse_line(
        image, row, axis=axis, table=table, threshold=threshold, min_contrast=min_contrast
    )
    if ax is None:
        _, ax = plt.subplots(3, 1, sharex=True, figsize=(8, 6))
    x = np.arange(analysis.profile.shape[0])
    ax[0].plot(x, analysis.profile, color="black", lw=0.8)
    ax[0].set_ylabel("log gray level")
    ax[0].set_ylim(0, 255)
    ax[1].plot(x, analysis.gradient, color="tab:blue", lw=0.8)
    for t in (threshold, -threshold):
        ax[1].axhline(t, color="tab:red", lw=0.6)
    ax[1].set_ylabel("G(x)")
    e = analysis.edges
    ax[2].vlines(e.pos, 0, e.contrast, colors=np.where(e.direction > 0, "tab:green", "tab:red"))
    ax[2].set_ylabel("ΔB")
    ax[2].set_ylim(0, 255)
    ax[2].set_xlabel(f"pixel along {axis[:-1]} {analysis.index}")
    return ax


def require_matplotlib():
    """Import matplotlib.pyplot with the Agg backend, or say how to install it."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise ImportError("plotting needs matplotlib: pip install 'vislandmark[plot]'") from None
    return plt
