"""Figures drawn with matplotlib (``pip install 'vislandmark[plot]'``): the line analysis of
thesis Fig. 6.1, a target's ideal profile with its allowances (Fig. 5.2), and where the
recognition of a target stopped. Figures are drawn off screen, without pyplot, unless a caller
asks for pyplot's axes (:func:`plot_line`): the backend of a loaded pyplot is never changed.
"""

from __future__ import annotations

import textwrap

import numpy as np

from .._validate import check_image
from ..extraction.logtable import LogTable
from .analysis import LineAnalysis, analyse_line, ideal_profile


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


def plot_target(target, path, size: tuple[int, int] = (900, 500)) -> None:
    """Write :func:`target_figure` to a PNG of ``size`` (width, height) pixels.

    Raises
    ------
    ImportError
        matplotlib is not installed (``pip install vislandmark[plot]``).
    """
    target_figure(target, size).savefig(path)


RATIO_COLOURS = ("tab:blue", "tab:purple", "tab:orange", "tab:brown", "tab:pink", "tab:cyan")
"""The colours of the ratio windows of one identifier, edge after edge: none is an edge's
green or red, nor the grey of the zero line."""

LEVEL_HATCH = "////"
"""How a level allowance is drawn: hatched, in its edge's colour."""


def target_figure(target, size: tuple[int, int] = (900, 500)):
    """Each identifier's ideal profile with its allowances (thesis Fig. 5.2), as a matplotlib
    Figure.

    Each edge is a bar from its low to its high level (log levels relative to the primary
    edge's level), green rising and red falling, numbered as ``targets --show`` numbers them;
    its level allowance is a hatched box in its colour. Every edge placed by a ratio has its
    own band, in its own colour and on its own strip under the profile, over the positions
    its ratio window allows (in units of l1), labelled with the edge and the window: windows
    that overlap along the line stay apart.
    """
    fig = _figure(size)
    idents = list(target.horizontal) + list(target.vertical)
    names = [f"horizontal[{i}]" for i in range(len(target.horizontal))] + [
        f"vertical[{i}]" for i in range(len(target.vertical))
    ]
    axes = fig.subplots(len(idents), 1, squeeze=False)
    for ax, ident, name in zip(axes[:, 0], idents, names):
        handles = _draw_profile(ax, ident)
        ax.set_title(f"{target.name} {name}", fontsize=9)
        ax.legend(
            handles=handles,
            loc="upper left",
            bbox_to_anchor=(1.01, 1.0),
            fontsize=7,
            borderaxespad=0,
        )
    axes[-1, 0].set_xlabel("position along the line, in units of l1 (primary at 0, second at ±1)")
    fig.tight_layout()
    return fig


def _draw_profile(ax, ident) -> list:
    """One identifier's edges, level allowances and ratio windows on ``ax``; the legend's
    handles."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch, Rectangle

    x, bands = ideal_profile(ident)
    placed: list[tuple[float, float]] = []
    span = max(float(np.ptp(x)), 1.0)
    for k, (xk, (low, high, lv0, lv1), spec) in enumerate(zip(x, bands, ident.edges)):
        colour = "tab:green" if spec.direction > 0 else "tab:red"
        ax.vlines(xk, low, high, colors=colour, lw=2)
        if spec.level is not None and k > 0:
            ax.add_patch(
                Rectangle(
                    (xk - 0.04 * span, lv0),
                    0.08 * span,
                    lv1 - lv0,
                    fill=False,
                    ec=colour,
                    hatch=LEVEL_HATCH,
                    lw=0.8,
                )
            )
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
    handles = [
        Line2D([], [], color="tab:green", lw=2, label="rising edge (low..high)"),
        Line2D([], [], color="tab:red", lw=2, label="falling edge (low..high)"),
    ]
    if any(spec.level is not None for spec in ident.edges[1:]):
        handles.append(Patch(fill=False, ec="0.2", hatch=LEVEL_HATCH, label="level allowance"))
    windows = [(k, spec) for k, spec in enumerate(ident.edges) if spec.ratio is not None]
    strip = 14.0
    for n, (k, spec) in enumerate(windows):
        lo, hi = sorted((spec.side * spec.ratio[0], spec.side * spec.ratio[1]))
        y0 = bottom - (n + 1) * strip
        handles.append(
            ax.add_patch(
                Rectangle(
                    (lo, y0 + 2),
                    hi - lo,
                    strip - 4,
                    color=RATIO_COLOURS[n % len(RATIO_COLOURS)],
                    alpha=0.45,
                    lw=0,
                    label=f"edge {k + 1} ratio window: l/l1 {spec.ratio[0]:g}..{spec.ratio[1]:g}"
                    f" (±{spec.slack:g} px)",
                )
            )
        )
        ax.text(hi, y0 + strip / 2, f" {k + 1}", va="center", fontsize=7)
    ax.set_ylim(bottom - len(windows) * strip, top)
    ax.axhline(0, color="0.6", lw=0.5)
    ax.set_ylabel("level − primary's,\nlog levels", fontsize=8)
    return handles


CRITERION_COLOURS = {
    "matched": "tab:green",
    "distance": "tab:orange",
    "ratio": "tab:purple",
    "direction": "tab:red",
    "contrast": "tab:blue",
    "level": "tab:olive",
    "exclusive": "tab:brown",
    "too few edges": "tab:cyan",
    "no edge": "0.75",
}
"""The colour of each outcome of a row in :func:`explanation_figure` (see
:attr:`Explanation.outcome <vislandmark.recognition.explain.Explanation>`)."""

DETECTION_COLOUR = "magenta"
"""The colour of the detection drawn when the target is found."""


def plot_explanation(frame: np.ndarray, explanation, path, size: tuple[int, int] = (900, 600)):
    """Write :func:`explanation_figure` to a PNG of ``size`` (width, height) pixels.

    Raises
    ------
    ImportError
        matplotlib is not installed (``pip install vislandmark[plot]``).
    """
    explanation_figure(frame, explanation, size).savefig(path)


def explanation_figure(frame: np.ndarray, explanation, size: tuple[int, int] = (900, 600)):
    """Where recognition of a target stopped, as a matplotlib Figure: the box of the frame (or
    the whole frame), every row of it coloured by the criterion that stopped the horizontal
    search there (green where the row carries the whole identifier, grey where it has no
    edge), the detection when the target is found (its horizontal find, its extent and its
    centre), a legend, axes in pixels and the explanation's message as the title.

    Parameters
    ----------
    frame : ndarray, shape (H, W)
        The frame that was explained.
    explanation : Explanation
        From :func:`~vislandmark.recognition.explain.explain`.
    size : (int, int)
        Width and height, pixels.
    """
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch, Rectangle

    frame = check_image(frame, "frame")
    gray = frame if frame.dtype == np.uint8 else (frame >> 2).astype(np.uint8)
    height, width = gray.shape
    box = explanation.box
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
    shown: dict[str, str] = {}
    for row, outcome in explanation.outcome:
        colour = CRITERION_COLOURS[outcome]
        ax.add_patch(Rectangle((x0 - 0.5, row - 0.5), x1 - x0, 1, color=colour, alpha=0.35, lw=0))
        shown[outcome] = colour
    handles = [Patch(color=c, alpha=0.6, label=_outcome_label(k)) for k, c in shown.items()]
    if explanation.area is not None:
        ax0, ay0, ax1, ay1 = explanation.area
        style = "--" if explanation.stage == "vertical" else "-"
        ax.add_patch(
            Rectangle(
                (ax0 - 0.5, ay0 - 0.5), ax1 - ax0, ay1 - ay0, fill=False, ec="yellow", ls=style
            )
        )
        area = "local area" if explanation.stage == "vertical" else "box"
        handles.append(Patch(fill=False, ec="yellow", ls=style, label=area))
    detection = explanation.detection
    if detection is not None:
        for rect, style in ((detection.box, "-"), (detection.extent, ":")):
            ax.add_patch(
                Rectangle(
                    (rect[0], rect[1]),
                    rect[2] - rect[0],
                    rect[3] - rect[1],
                    fill=False,
                    ec=DETECTION_COLOUR,
                    ls=style,
                    lw=1.2,
                )
            )
        ax.plot(*detection.center, marker="+", ms=12, mew=2, color=DETECTION_COLOUR)
        handles += [
            Patch(fill=False, ec=DETECTION_COLOUR, label="detection: horizontal find"),
            Patch(fill=False, ec=DETECTION_COLOUR, ls=":", label="detection: extent"),
            Line2D(
                [],
                [],
                marker="+",
                ms=9,
                mew=2,
                ls="",
                color=DETECTION_COLOUR,
                label="detection: centre",
            ),
        ]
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
    return fig


def _outcome_label(outcome: str) -> str:
    if outcome == "matched":
        return "carries the identifier"
    if outcome in ("no edge", "too few edges"):
        return outcome
    return f"fails on {outcome}"
