"""The survey's figure: the path and the marks with their error ellipses (the ``plot`` extra)."""

from __future__ import annotations

import math

import numpy as np

from .result import SurveyResult

ELLIPSE_SIGMAS = 2.0
"""The ellipses drawn hold this many standard deviations (in every direction)."""

DPI = 100
"""Pixels per inch of the figures drawn."""

FIGURE_SIZE = (9, 7)
"""The size of a figure drawn without axes given, inches."""

TITLE_LEFT_OUT = 8
"""Most marks left out that the title names."""


def plot_survey(result: SurveyResult, ax=None, *, truth=None):
    """Draw the surveyed path and marks on matplotlib axes, metres, equal scale.

    The path of the poses; every placed mark with its 2-sigma error ellipse (from the graph's
    covariance, exaggerated by ``ELLIPSE_SIGMAS``, never scaled), and its id; the known marks
    as distinct markers; the marks left out (at the last ray's end, if any) are listed in the
    title, not drawn.

    Parameters
    ----------
    result : SurveyResult
    ax : matplotlib Axes, optional
        Where to draw; a new off-screen figure by default.
    truth : MarkMap or ndarray of shape (N, 3), optional
        The true marks (drawn as small crosses) and/or, as an array, the true path.

    Returns
    -------
    matplotlib Axes

    Raises
    ------
    ImportError
        matplotlib is not installed (``pip install 'vislandmark[plot]'``).
    """
    if not isinstance(result, SurveyResult):
        raise TypeError(f"The parameter `result` must be a SurveyResult, got {result!r}")
    try:
        from matplotlib.figure import Figure
        from matplotlib.patches import Ellipse
    except ImportError:
        raise ImportError("plotting needs matplotlib: pip install 'vislandmark[plot]'") from None
    if ax is None:
        ax = Figure(figsize=FIGURE_SIZE, dpi=DPI).subplots()
    _draw_path(ax, result.poses, truth)
    placed = result.placed
    known = [m for m in result.marks if m.known]
    if placed:
        _draw_placed(ax, placed, Ellipse)
    if known:
        _draw_known(ax, known)
    ax.set_title(_title(result, len(placed), len(known)), fontsize=9)
    ax.set_xlabel("x, metres")
    ax.set_ylabel("y, metres")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.25)
    ax.legend(loc="best", fontsize=7, framealpha=0.85)
    return ax


def _draw_path(ax, poses: np.ndarray, truth) -> None:
    """The estimated path and its start; the true path or the true marks when given."""
    ax.plot(poses[:, 0], poses[:, 1], color="0.35", lw=1.0, label="path (estimated)")
    ax.plot(poses[:1, 0], poses[:1, 1], "o", color="0.35", ms=4, label="start")
    if truth is not None and not hasattr(truth, "marks"):
        path = np.asarray(truth, dtype=float)
        ax.plot(path[:, 0], path[:, 1], ls=":", color="tab:green", lw=1.0, label="path (true)")
    elif truth is not None:
        xy = truth.xy
        ax.plot(xy[:, 0], xy[:, 1], "x", color="tab:green", ms=6, label="marks (true)")


def _draw_placed(ax, placed, ellipse) -> None:
    """The placed marks with their ellipses (``ellipse``: matplotlib's patch) and ids."""
    xy = np.array([[m.x, m.y] for m in placed])
    ax.plot(xy[:, 0], xy[:, 1], "o", color="tab:blue", ms=4, label="marks placed")
    for m in placed:
        width, height, angle = _ellipse(m.covariance)
        ax.add_patch(
            ellipse((m.x, m.y), width, height, angle=angle, fill=False, color="tab:blue", lw=0.8)
        )
        ax.annotate(m.id, (m.x, m.y), textcoords="offset points", xytext=(4, 4), fontsize=7)
    ax.plot([], [], color="tab:blue", lw=0.8, label=f"{ELLIPSE_SIGMAS:g}-sigma ellipse")


def _draw_known(ax, known) -> None:
    """The known marks seen, as squares, with their ids."""
    xy = np.array([[m.x, m.y] for m in known])
    ax.plot(xy[:, 0], xy[:, 1], "s", mfc="none", color="tab:red", ms=8, label="marks known")
    for m in known:
        ax.annotate(
            m.id,
            (m.x, m.y),
            textcoords="offset points",
            xytext=(4, -10),
            fontsize=7,
            color="tab:red",
        )


def _title(result: SurveyResult, placed: int, known: int) -> str:
    """The figure's title: the counts, and the first :data:`TITLE_LEFT_OUT` marks left out."""
    title = f"survey: {placed} marks placed, {known} known"
    if result.left_out:
        title += ", left out: " + ", ".join(m.mark for m in result.left_out[:TITLE_LEFT_OUT])
        if len(result.left_out) > TITLE_LEFT_OUT:
            title += ", ..."
    return title


def save_survey_plot(
    result: SurveyResult, path, *, truth=None, size=(FIGURE_SIZE[0] * DPI, FIGURE_SIZE[1] * DPI)
) -> None:
    """Write :func:`plot_survey`'s figure to an image file of ``size`` (width, height) pixels.

    Raises
    ------
    ImportError
        matplotlib is not installed.
    ValueError
        The file cannot be written; the message names it.
    """
    try:
        from matplotlib.figure import Figure
    except ImportError:
        raise ImportError("plotting needs matplotlib: pip install 'vislandmark[plot]'") from None
    fig = Figure(figsize=(size[0] / DPI, size[1] / DPI), dpi=DPI)
    plot_survey(result, fig.subplots(), truth=truth)
    fig.tight_layout()
    try:
        fig.savefig(path)
    except OSError as exc:
        raise ValueError(f"{path}: cannot be written ({exc.strerror or exc})") from None


def _ellipse(covariance) -> tuple[float, float, float]:
    """Width, height (metres, ``ELLIPSE_SIGMAS`` each side) and angle (degrees) of the ellipse
    of a 2 x 2 covariance."""
    values, vectors = np.linalg.eigh(np.asarray(covariance, dtype=float))
    values = np.clip(values, 0.0, None)
    angle = math.degrees(math.atan2(vectors[1, 1], vectors[0, 1]))
    return (
        2 * ELLIPSE_SIGMAS * math.sqrt(values[1]),
        2 * ELLIPSE_SIGMAS * math.sqrt(values[0]),
        angle,
    )
