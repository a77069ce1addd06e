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
    _draw_line_panels(ax, analysis)
    return ax


def _draw_line_panels(ax, analysis: LineAnalysis) -> None:
    """Fig. 6.1's three panels on three matplotlib axes."""
    x = np.arange(analysis.profile.shape[0])
    ax[0].plot(x, analysis.profile, color="black", lw=0.8)
    ax[0].set_ylabel("log gray level")
    ax[0].set_ylim(0, 255)
    ax[1].plot(x, analysis.gradient, color="tab:blue", lw=0.8)
    for t in (analysis.threshold, -analysis.threshold):
        ax[1].axhline(t, color="tab:red", lw=0.6)
    ax[1].set_ylabel("G(x)")
    e = analysis.edges
    ax[2].vlines(e.pos, 0, e.contrast, colors=np.where(e.direction > 0, "tab:green", "tab:red"))
    ax[2].set_ylabel("ΔB")
    ax[2].set_ylim(0, 255)
    kind = "row" if analysis.axis == "rows" else "column"
    ax[2].set_xlabel(f"pixel along {kind} {analysis.index}")


def require_matplotlib():
    """Import matplotlib.pyplot with the Agg backend, or say how to install it."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise ImportError("plotting needs matplotlib: pip install 'vislandmark[plot]'") from None
    return plt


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
    plt = require_matplotlib()
    dpi = 100
    fig, ax = plt.subplots(3, 1, sharex=True, figsize=(size[0] / dpi, size[1] / dpi), dpi=dpi)
    _draw_line_panels(ax, analysis)
    if span is not None:
        ax[2].set_xlim(span[0], span[1] - 1)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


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
    """Draw each identifier's ideal profile with its tolerances to a PNG (thesis Fig. 5.2)."""
    plt = require_matplotlib()
    idents = list(target.horizontal) + list(target.vertical)
    names = [f"horizontal[{i}]" for i in range(len(target.horizontal))] + [
        f"vertical[{i}]" for i in range(len(target.vertical))
    ]
    dpi = 100
    fig, axes = plt.subplots(
        len(idents), 1, figsize=(size[0] / dpi, size[1] / dpi), dpi=dpi, squeeze=False
    )
    for ax, ident, name in zip(axes[:, 0], idents, names):
        x, bands = ideal_profile(ident)
        for k, (xk, (low, high, lv0, lv1), spec) in enumerate(zip(x, bands, ident.edges)):
            colour = "tab:green" if spec.direction > 0 else "tab:red"
            ax.vlines(xk, low, high, colors=colour, lw=2)
            ax.fill_between([xk - 0.05, xk + 0.05], lv0, lv1, color=colour, alpha=0.25)
            ax.annotate(f"{k + 1}", (xk, high), textcoords="offset points", xytext=(3, 3))
            if spec.ratio is not None:
                ax.axvspan(spec.side * spec.ratio[0], spec.side * spec.ratio[1], color="0.9")
        ax.axhline(0, color="0.6", lw=0.5)
        ax.set_ylabel("level − primary")
        ax.set_title(f"{target.name} {name}", fontsize=9)
    axes[-1, 0].set_xlabel("position along the line, in units of l1 (primary at 0)")
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
