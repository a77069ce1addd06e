"""Pictures for operators: detections on a frame, the line analysis of thesis Fig. 6.1, a
target's profile, and why a target is not found.

The line analysis shows one scanned line in three panels, as the thesis's display did: the log
gray profile, the differential profile with the threshold, and the log difference of the edges
that pass it.

:mod:`~vislandmark.viz.analysis`
    What the pictures show, as data: :func:`analyse_line`, :func:`ideal_profile`.
:mod:`~vislandmark.viz.overlays`
    Drawn with OpenCV alone: :func:`draw_detections`, :func:`line_analysis_image`.
:mod:`~vislandmark.viz.plots`
    Drawn with matplotlib (``pip install 'vislandmark[plot]'``): :func:`plot_line`,
    :func:`save_line_plot`, :func:`plot_target`, :func:`plot_explanation`.
:mod:`~vislandmark.viz.text`
    As text: :func:`format_line`, :func:`format_target`.
"""

from .analysis import LineAnalysis, analyse_line, ideal_profile
from .overlays import COLOURS, draw_detections, line_analysis_image
from .plots import (
    CRITERION_COLOURS,
    plot_explanation,
    plot_line,
    plot_target,
    require_matplotlib,
    save_line_plot,
)
from .text import format_line, format_target

__all__ = [
    "COLOURS",
    "CRITERION_COLOURS",
    "LineAnalysis",
    "analyse_line",
    "draw_detections",
    "format_line",
    "format_target",
    "ideal_profile",
    "line_analysis_image",
    "plot_explanation",
    "plot_line",
    "plot_target",
    "require_matplotlib",
    "save_line_plot",
]
