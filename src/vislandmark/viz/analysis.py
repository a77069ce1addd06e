"""What the pictures show, as data: one line through the extraction stages (thesis Fig. 5.3,
Fig. 6.1), and the profile an identifier describes (Fig. 5.2)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validate import check_choice, check_int
from ..extraction.edges import Edges, extract_edges
from ..extraction.gradient import central_difference
from ..extraction.logtable import LogTable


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
    edges = extract_edges(log, axis=axis, threshold=threshold, min_contrast=min_contrast, roi=roi)
    profile = log[index] if axis == "rows" else log[:, index]
    gradient = central_difference(profile[None, :].copy())[0]
    return LineAnalysis(axis, index, profile.copy(), gradient, edges, threshold, min_contrast)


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
