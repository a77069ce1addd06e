"""Pictures for operators: detections drawn on a frame, and the line analysis of thesis Fig. 6.1.

The line analysis shows one scanned line in three panels, as the thesis's display did: the log
gray profile, the differential profile with the threshold, and the log difference of the edges
that pass it. :func:`line_analysis_image` draws it with OpenCV alone; :func:`plot_line` draws
it on a matplotlib axis (``pip install vislandmark[plot]``).
"""

from __future__ import annotations

import math
import textwrap
from dataclasses import dataclass

import cv2
import numpy as np

from ._validate import check_choice, check_image, check_int
from .extraction.edges import Edges, extract_edges
from .extraction.gradient import central_difference
from .extraction.logtable import LogTable
from .recognition.recognizer import Recognition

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


FONT = cv2.FONT_HERSHEY_SIMPLEX
FONT_SCALE = 0.38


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
    _draw_line_panels(ax, analysis)
    return ax


def _draw_line_panels(ax, analysis: LineAnalysis) -> None:
    """Fig. 6.1's three panels on three matplotlib axes, with units and legends."""
    x = np.arange(analysis.profile.shape[0])
    ax[0].plot(x, analysis.profile, color="black", lw=0.8, label="log gray level")
    ax[0].set_ylabel("log gray level\n(0-255)")
    ax[0].set_ylim(0, 255)
    ax[1].plot(x, analysis.gradient, color="tab:blue", lw=0.8, label="G(x) = I(x+1) − I(x−1)")
    for n, t in enumerate((analysis.threshold, -analysis.threshold)):
        label = f"threshold ±{analysis.threshold}" if n == 0 else None
        ax[1].axhline(t, color="tab:red", lw=0.6, ls="--", label=label)
    ax[1].set_ylabel("G(x), log levels")
    ax[1].set_ylim(-255, 255)
    e = analysis.edges
    rising = e.direction > 0
    ax[2].vlines(e.pos[rising], 0, e.contrast[rising], colors="tab:green", label="rising edge")
    ax[2].vlines(e.pos[~rising], 0, e.contrast[~rising], colors="tab:red", label="falling edge")
    ax[2].axhline(
        analysis.min_contrast,
        color="0.5",
        lw=0.6,
        ls=":",
        label=f"min contrast {analysis.min_contrast:g}",
    )
    ax[2].set_ylabel("ΔB = high − low,\nlog levels")
    ax[2].set_ylim(0, 255)
    kind = "row" if analysis.axis == "rows" else "column"
    ax[2].set_xlabel(f"pixel along {kind} {analysis.index}")
    for a in ax:
        a.legend(loc="upper right", fontsize=7, framealpha=0.85)
        a.grid(alpha=0.25)


def require_matplotlib():
    """matplotlib.pyplot, imported as it is (its backend is never changed: a notebook keeps
    its inline figures), or say how to install it."""
    try:
        import matplotlib.pyplot as plt
    except ImportError:
        raise ImportError("plotting needs matplotlib: pip install 'vislandmark[plot]'") from None
    return plt


def _figure(size: tuple[int, int], dpi: int = 100):
    """A matplotlib Figure drawn off screen, without pyplot (so no backend is touched)."""
    try:
        from matplotlib.figure import Figure
    except ImportError:
        raise ImportError("plotting needs matplotlib: pip install 'vislandmark[plot]'") from None
    return Figure(figsize=(size[0] / dpi, size[1] / dpi), dpi=dpi)


def format_line(analysis: LineAnalysis, span: tuple[int, int] | None = None) -> str:
    """The edges of one analysed line as a table, as thesis Fig. 5.3 (d) lists them."""
    start, stop = span if span is not None else (0, analysis.profile.shape[0])
    e = analysis.edges
    keep = (e.pos >= start) & (e.pos < stop)
    kind = "row" if analysis.axis == "rows" else "column"
    lines = [
        f"{kind} {analysis.index}, pixels {start}..{stop - 1}: {int(keep.sum())} edges "
        f"(|G| > {analysis.threshold}, contrast >= {analysis.min_contrast:g})",
        f"{'#':>3} {'position':>8} {'direction':>9} {'high':>7} {'low':>7} {'contrast':>8} "
        f"{'level':>7}",
    ]
    for n, i in enumerate(np.flatnonzero(keep), start=1):
        direction = "rising" if e.direction[i] > 0 else "falling"
        lines.append(
            f"{n:>3} {e.pos[i]:>8} {direction:>9} {e.high[i]:7.1f} {e.low[i]:7.1f} "
            f"{e.contrast[i]:8.1f} {e.level[i]:7.1f}"
        )
    return "\n".join(lines)


def save_line_plot(
    analysis: LineAnalysis,
    path,
    size: tuple[int, int] = (900, 600),
    span: tuple[int, int] | None = None,
) -> None:
    """Write thesis Fig. 6.1 for one analysed line to a PNG of ``size`` (width, height) pixels.

    Raises
    ------
    ImportError
        matplotlib is not installed (``pip install vislandmark[plot]``).
    """
    fig = _figure(size)
    ax = fig.subplots(3, 1, sharex=True)
    _draw_line_panels(ax, analysis)
    if span is not None:
        ax[2].set_xlim(span[0], span[1] - 1)
    fig.tight_layout()
    fig.savefig(path)


def format_target(target) -> str:
    """A target as the thesis's processing dialogue shows it (Fig. 5.2, 5.5), as text."""
    out = [f"{target.name}: {target.description}".rstrip(": ")]
    groups = [("horizontal", target.horizontal), ("vertical", target.vertical)]
    for axis, idents in groups:
        for n, ident in enumerate(idents):
            label = f"{axis}[{n}]" if len(idents) > 1 else axis
            extra = f", margin {ident.margin:g}" if axis == "vertical" else ""
            out.append(
                f"  {label}: step {ident.step}, min_lines {ident.min_lines}, "
                f"exclusive {'yes' if ident.exclusive else 'no'}{extra}"
            )
            out.append(
                f"    {'#':>2} {'role':<8} {'side':<6} {'distance/ratio':<22} "
                f"{'direction':<9} {'contrast':<14} {'level':<14}"
            )
            for k, spec in enumerate(ident.edges):
                role = "primary" if k == 0 else "second" if k == 1 else f"edge {k + 1}"
                side = "-" if spec.side is None else ("right" if spec.side > 0 else "left")
                if spec.distance is not None:
                    where = f"l1 {spec.distance[0]:g}..{spec.distance[1]:g} px"
                elif spec.ratio is not None:
                    where = f"l/l1 {spec.ratio[0]:g}..{spec.ratio[1]:g} ±{spec.slack:g} px"
                else:
                    where = "-"
                direction = "rising" if spec.direction > 0 else "falling"
                contrast = f"{spec.contrast[0]:g}..{spec.contrast[1]:g}"
                level = "-" if spec.level is None else f"{spec.level[0]:g}..{spec.level[1]:g}"
                out.append(
                    f"    {k + 1:>2} {role:<8} {side:<6} {where:<22} {direction:<9} "
                    f"{contrast:<14} {level:<14}"
                )
    if target.geometry.aspect is not None:
        low, high = target.geometry.aspect
        out.append(f"  geometry: aspect {low:g}..{high:g}")
    return "\n".join(out)


def ideal_profile(identifier) -> tuple[np.ndarray, list[tuple[float, float, float, float]]]:
    """The profile an identifier describes, in units of l1 along the line.

    Returns the positions of its edges (the middle of each allowance; the primary at 0, the
    second at ±1) and, per edge, (low, high, level range low, level range high) in log levels
    relative to the primary edge's level.
    """
    positions, bands = [], []
    for k, spec in enumerate(identifier.edges):
        if k == 0:
            x = 0.0
        elif k == 1:
            x = float(spec.side)
        else:
            x = spec.side * (spec.ratio[0] + spec.ratio[1]) / 2
        level = (0.0, 0.0) if spec.level is None or k == 0 else spec.level
        middle = (level[0] + level[1]) / 2
        c = (spec.contrast[0] + spec.contrast[1]) / 2
        positions.append(x)
        bands.append((middle - c / 2, middle + c / 2, level[0], level[1]))
    return np.array(positions), bands


def plot_target(target, path, size: tuple[int, int] = (900, 500)) -> None:
    """Draw each identifier's ideal profile with its tolerances to a PNG (thesis Fig. 5.2).

    Each edge is a bar from its low to its high level (log levels relative to the primary
    edge's level), green rising and red falling, numbered as ``targets --show`` numbers them;
    the shaded band is its level allowance, the gray span where a ratio puts it.
    """
    fig = _figure(size)
    idents = list(target.horizontal) + list(target.vertical)
    names = [f"horizontal[{i}]" for i in range(len(target.horizontal))] + [
        f"vertical[{i}]" for i in range(len(target.vertical))
    ]
    axes = fig.subplots(len(idents), 1, squeeze=False)
    for ax, ident, name in zip(axes[:, 0], idents, names):
        x, bands = ideal_profile(ident)
        placed: list[tuple[float, float]] = []
        span = max(float(np.ptp(x)), 1.0)
        for k, (xk, (low, high, lv0, lv1), spec) in enumerate(zip(x, bands, ident.edges)):
            colour = "tab:green" if spec.direction > 0 else "tab:red"
            ax.vlines(xk, low, high, colors=colour, lw=2)
            ax.fill_between([xk - 0.05, xk + 0.05], lv0, lv1, color=colour, alpha=0.25)
            if spec.ratio is not None:
                ax.axvspan(spec.side * spec.ratio[0], spec.side * spec.ratio[1], color="0.9")
            y = high
            while any(abs(xk - px) < 0.06 * span and abs(y - py) < 18 for px, py in placed):
                y += 18
            placed.append((xk, y))
            ax.annotate(
                f"{k + 1}",
                (xk, y),
                textcoords="offset points",
                xytext=(3, 2),
                fontsize=8,
                annotation_clip=False,
            )
        top = max(py for _, py in placed) + 25
        bottom = min(b[0] for b in bands) - 10
        ax.set_ylim(bottom, top)
        ax.axhline(0, color="0.6", lw=0.5)
        ax.set_ylabel("level − primary's,\nlog levels", fontsize=8)
        ax.set_title(f"{target.name} {name}", fontsize=9)
        ax.plot([], [], color="tab:green", lw=2, label="rising edge (low..high)")
        ax.plot([], [], color="tab:red", lw=2, label="falling edge (low..high)")
        ax.fill_between([], [], [], color="0.5", alpha=0.25, label="level allowance")
        if any(spec.ratio is not None for spec in ident.edges):
            ax.fill_between([], [], [], color="0.9", label="ratio window")
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, borderaxespad=0)
    axes[-1, 0].set_xlabel("position along the line, in units of l1 (primary at 0, second at ±1)")
    fig.tight_layout()
    fig.savefig(path)


CRITERION_COLOURS = {
    "matched": "tab:green",
    "distance": "tab:orange",
    "ratio": "tab:purple",
    "direction": "tab:red",
    "contrast": "tab:blue",
    "level": "tab:olive",
    "exclusive": "tab:brown",
}
"""The colour of each outcome of a row in :func:`plot_explanation`."""


def plot_explanation(frame: np.ndarray, explanation, path, size: tuple[int, int] = (900, 600)):
    """Draw where recognition of a target stopped to a PNG: the box of the frame (or the whole
    frame), each row coloured by the criterion that stopped the horizontal search there (green
    where the row carries the whole identifier), with a legend, axes in pixels and the
    explanation's message as the title.

    Parameters
    ----------
    frame : ndarray, shape (H, W)
        The frame that was explained.
    explanation : Explanation
        From :func:`~vislandmark.recognition.explain.explain`.
    path : str or Path
        The PNG.
    size : (int, int)
        Width and height, pixels.
    """
    frame = check_image(frame, "frame")
    gray = frame if frame.dtype == np.uint8 else (frame >> 2).astype(np.uint8)
    height, width = gray.shape
    box = explanation.area if explanation.stage != "vertical" else None
    x0, y0, x1, y1 = box if box is not None else (0, 0, width, height)
    pad = max(4, (x1 - x0) // 4, (y1 - y0) // 4)
    vx0, vy0 = max(0, x0 - pad), max(0, y0 - pad)
    vx1, vy1 = min(width, x1 + pad), min(height, y1 + pad)
    fig = _figure(size)
    ax = fig.subplots()
    ax.imshow(
        gray[vy0:vy1, vx0:vx1],
        cmap="gray",
        vmin=0,
        vmax=255,
        extent=(vx0 - 0.5, vx1 - 0.5, vy1 - 0.5, vy0 - 0.5),
        interpolation="nearest",
    )
    from matplotlib.patches import Patch, Rectangle

    shown = {}
    for row, outcome in explanation.outcome:
        colour = CRITERION_COLOURS.get(outcome, "tab:gray")
        ax.add_patch(Rectangle((x0 - 0.5, row - 0.5), x1 - x0, 1, color=colour, alpha=0.35, lw=0))
        shown[outcome] = colour
    if explanation.area is not None:
        ax0, ay0, ax1, ay1 = explanation.area
        style = "--" if explanation.stage == "vertical" else "-"
        ax.add_patch(
            Rectangle(
                (ax0 - 0.5, ay0 - 0.5), ax1 - ax0, ay1 - ay0, fill=False, ec="yellow", ls=style
            )
        )
    handles = [Patch(color=c, alpha=0.6, label=_outcome_label(k)) for k, c in shown.items()]
    if explanation.area is not None:
        area = "local area" if explanation.stage == "vertical" else "box"
        handles.append(Patch(fill=False, ec="yellow", label=area))
    if handles:
        ax.legend(
            handles=handles,
            loc="upper left",
            bbox_to_anchor=(1.01, 1.0),
            fontsize=8,
            title="row outcome",
            title_fontsize=8,
            borderaxespad=0,
        )
    ax.set_xlim(vx0 - 0.5, vx1 - 0.5)
    ax.set_ylim(vy1 - 0.5, vy0 - 0.5)
    ax.set_xlabel("u, pixels")
    ax.set_ylabel("v, pixels")
    title = f"{explanation.target}: {explanation.stage}: {explanation.message}"
    ax.set_title("\n".join(textwrap.wrap(title, 90)), fontsize=8)
    fig.tight_layout()
    fig.savefig(path)


def _outcome_label(outcome: str) -> str:
    if outcome == "matched":
        return "carries the identifier"
    return f"fails on {outcome}"
