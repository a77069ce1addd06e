"""Teaching a target from examples of the mark (thesis §4.1, §5.2, Fig. 5.5, Fig. 6.1).

The thesis's operator read the brightness ratios of a mark off the line display and typed them
into a target file. :func:`teach` does the same from a box drawn around the mark, and chooses
for discrimination, not only for repetition:

1. the edge sequences that repeat across the rows of the box, and every run of two to
   ``max_edges`` consecutive edges of them, are the candidate identifiers (a weak edge that
   drops out on some rows leaves a shorter sequence, itself a candidate);
2. each candidate is measured on every line that carries it; the strongest edge is the primary
   one, and the distance, ratio, contrast and level allowances come from the spread across the
   lines, widened by :class:`TeachMargins` (several examples pool their lines);
3. every candidate is tried, all at once, on the examples, on them scaled (×0.5, ×0.75, ×1.5),
   dimmed (×0.3) and rolled (±10°), on clutter frames of the simulator
   (:func:`clutter_frames`), on every built-in target's mark but the one the example shows,
   and on near-misses made from the example (inverted, mirrored, an extra feature beside it,
   cut short: :mod:`.near_misses`); copies of the mark elsewhere in an example's frame are
   finds, not false ones. The one with the fewest false detections that finds its examples
   wins, then the one found most often: three or more edges, a vertical identifier and a span
   across the box's width preferred;
4. the vertical identifier comes from the columns of the box in the same way, and the
   target's ``anchor`` puts the detection's centre at the box's centre;
5. every row band and column band of the box (the lines that carry one edge sequence at one
   place: those across one row, or one column, of a pattern of cells) is one of every
   candidate's ``bands`` (:mod:`.bands`), so that an extra feature beside any of them rejects
   the find.

:class:`Teaching` holds the target and its table of finds and false detections.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._validate import check_box, check_image, check_int
from ..extraction.edges import extract_edges
from ..extraction.logtable import LogTable
from ..recognition.recognizer import Recognizer
from ..targets import Geometry, Identifier, Target
from .bands import ExampleBand, band_checks, example_bands
from .candidates import TeachMargins, _Candidate, _candidates
from .trials import CLUTTER_FRAMES, Trial, _anchored, _report, _score, _trial_frames

MIN_BOX = 9
"""Smallest box side, pixels: the contrast window of eq. 4-7 needs 9."""


@dataclass(frozen=True)
class Teaching:
    """The result of :func:`teach`.

    Attributes
    ----------
    target : Target
        The taught target.
    trials : tuple of Trial
        Its finds and false detections per kind of frame.
    candidates : int
        Candidate identifiers tried.
    feature_px : float
        The narrowest gap between two neighbouring edges of the horizontal identifier on the
        first example, pixels: it shrinks in proportion to the distance, and under about 5 px
        the contrast window of eq. 4-7 (pixels 3 and 4 beside an edge) reaches the next edge.
    offset : (float, float)
        Pixels from the box's centre to the middle of the vertical find's columns (x) and of
        the horizontal find's rows (y) on the first example: under a roll by an angle a the
        detection's centre moves by up to about ``hypot(*offset)·sin(a)``.
    unrejected : tuple of str
        One line per kind of near-miss of the example that the target fires on: which
        near-misses, and why.
    """

    target: Target
    trials: tuple[Trial, ...]
    candidates: int
    feature_px: float = 0.0
    offset: tuple[float, float] = (0.0, 0.0)
    unrejected: tuple[str, ...] = ()

    @property
    def problems(self) -> list[str]:
        """One line per reason not to use the target: it misses one of its own examples, or
        fires outside the box on one."""
        out = []
        for t in self.trials:
            if not t.label.startswith("example"):
                continue
            if t.found < t.frames:
                out.append(f"the taught target does not find its own {t.label} inside the box")
            if t.false:
                out.append(
                    f"the taught target fires {t.false} time(s) outside the box on its own "
                    f"{t.label}"
                )
        return out

    def table(self) -> str:
        """The trials as a table: frames, finds, false detections (on each kind of negative:
        clutter, each other mark, each near-miss), centre error (pixels), and the copies of
        the mark found outside the box where there are any."""
        w = max([14, *(len(t.label) for t in self.trials)])
        rows = [f"  {'frames':<{w}} {'n':>3} {'found':>6} {'false':>6} {'centre error':>13}"]
        for t in self.trials:
            found = f"{t.found}/{t.frames}" if t.expected else "-"
            error = f"{t.error:.2f} px" if t.error is not None else "-"
            copies = ""
            if t.copies:
                many = "copies" if t.copies > 1 else "copy"
                copies = f"  ({t.copies} {many} of the mark outside the box)"
            rows.append(
                f"  {t.label:<{w}} {t.frames:>3} {found:>6} {t.false:>6} {error:>13}{copies}"
            )
        return "\n".join(rows)


def teach_target(
    frame: np.ndarray,
    box: tuple[int, int, int, int],
    name: str,
    *,
    table: LogTable | None = None,
    threshold: int = 40,
    min_contrast: float = 20,
    margins: TeachMargins | None = None,
    description: str = "",
) -> Target:
    """Derive a target from one example of the mark: :func:`teach`'s target.

    Parameters
    ----------
    frame : ndarray, shape (H, W)
        Grabber readings.
    box : (x0, y0, x1, y1)
        Pixels around the mark (half-open); at least 9 x 9.
    name : str
        The new target's name.
    table, threshold, min_contrast, margins, description
        As for :func:`teach`.

    Returns
    -------
    Target
    """
    return teach(
        [(frame, box)],
        name,
        table=table,
        threshold=threshold,
        min_contrast=min_contrast,
        margins=margins,
        description=description,
    ).target


def teach(
    examples: Sequence[tuple[np.ndarray, tuple[int, int, int, int]]],
    name: str,
    *,
    table: LogTable | None = None,
    threshold: int = 40,
    min_contrast: float = 20,
    margins: TeachMargins | None = None,
    description: str = "",
    clutter: int = CLUTTER_FRAMES,
) -> Teaching:
    """Derive a target from examples of the mark, chosen for finds and against false ones.

    Parameters
    ----------
    examples : sequence of (frame, box)
        Grabber readings, shape (H, W), and the pixels around the mark in it
        (x0, y0, x1, y1, half-open, at least 9 x 9). The candidates come from the first; the
        others widen the allowances and are tried as well.
    name : str
        The new target's name.
    table : LogTable, optional
        Reading to log level conversion; the thesis's by default.
    threshold, min_contrast
        As for :class:`~vislandmark.recognition.Recognizer`, log levels.
    margins : TeachMargins, optional
        Allowances beyond the examples.
    description : str
        The target's description; by default the example's size.
    clutter : int
        Clutter frames (:func:`clutter_frames`) every candidate is tried on, 0 to 64.

    Returns
    -------
    Teaching
        The target (a horizontal identifier, a vertical one where the columns of the box carry
        a repeated sequence, the anchor at the box's centre) and its trials.

    Raises
    ------
    TypeError
        A box is not four integers.
    ValueError
        A box is outside its frame or smaller than :data:`MIN_BOX`, or no edge sequence repeats
        on at least 3 rows of the first box.
    """
    table = table if table is not None else LogTable.thesis()
    margins = margins if margins is not None else TeachMargins()
    clutter = check_int(clutter, "clutter", low=0, high=64)
    checked = _checked(examples, name)
    logs = [table.apply(frame) for frame, _ in checked]
    rows, cols = (
        [
            extract_edges(log, axis=axis, threshold=threshold, min_contrast=min_contrast, roi=box)
            for log, (_, box) in zip(logs, checked)
        ]
        for axis in ("rows", "cols")
    )
    horizontal = _candidates(rows, margins, min_lines=4)
    x0, y0, x1, y1 = checked[0][1]
    if not horizontal:
        raise ValueError(
            f"no edge sequence repeats on 3 or more rows of the box {(x0, y0, x1, y1)}: "
            f"found {len(rows[0])} edges; draw the box across the mark, or lower --threshold"
        )
    verticals = _vertical_picks(_candidates(cols, margins, min_lines=3), checked[0][1])
    options = []
    for h in horizontal:
        options.append((h, None))
        options += [(h, v) for v in verticals]
    bands = example_bands(rows[0], margins) + example_bands(cols[0], margins)
    targets = [
        _target(f"{name}#{i}", h, v, bands, description, checked[0][1])
        for i, (h, v) in enumerate(options)
    ]
    trials = _trial_frames(checked, table, clutter)
    recognizer = Recognizer(targets, table=table, threshold=threshold, min_contrast=min_contrast)
    scores = _score(recognizer, [t.name for t in targets], trials)
    best = _best(options, scores, x1 - x0)
    chosen = _anchored(targets[best], name, scores[best])
    final = Recognizer([chosen], table=table, threshold=threshold, min_contrast=min_contrast)
    h, v = options[best]
    offset = (
        0.0 if v is None else (v.run[0] + v.run[1]) / 2 - (x0 + x1 - 1) / 2,
        (h.run[0] + h.run[1]) / 2 - (y0 + y1 - 1) / 2,
    )
    unrejected = _unrejected(scores, best)
    return Teaching(chosen, _report(final, trials), len(options), h.gap, offset, unrejected)


def _checked(examples, name: str) -> list[tuple[np.ndarray, tuple[int, int, int, int]]]:
    """The examples as (frame, box) pairs, checked, and the name checked."""
    if not isinstance(name, str) or not name.strip() or not name.isprintable():
        raise ValueError(
            f"The parameter `name` must be a non-empty string of printable characters, got {name!r}"
        )
    if isinstance(examples, (str, bytes)) or not isinstance(examples, Sequence) or not examples:
        raise TypeError("The parameter `examples` must be a non-empty sequence of (frame, box)")
    checked = []
    for n, item in enumerate(examples):
        if not isinstance(item, (tuple, list)) or len(item) != 2:
            raise TypeError(f"The parameter `examples`[{n}] must be a pair (frame, box)")
        frame = check_image(item[0], "frame" if n == 0 else f"examples[{n}] frame")
        box = check_box(
            item[1], frame.shape, "box" if n == 0 else f"examples[{n}] box", min_size=MIN_BOX
        )
        checked.append((frame, tuple(int(v) for v in box)))
    return checked


def _vertical_picks(verticals: list[_Candidate], box: tuple[int, int, int, int]):
    """The vertical options: the longest well-repeated sequence, the most repeated one, one of
    three edges, and the one whose columns are centred on the box (both of 3 or more edges and
    of any), each once."""
    x0, _, x1, _ = box
    middle = (x0 + x1 - 1) / 2

    def off_centre(v: _Candidate) -> float:
        """Pixels from the middle of the vertical find's columns to the box's centre: under a
        roll its extent moves by this times the sine of the angle."""
        return abs((v.run[0] + v.run[1]) / 2 - middle)

    picks = [
        max(verticals, key=lambda c: (c.lines * c.size**2, c.size), default=None),
        max(verticals, key=lambda c: (c.lines, c.size), default=None),
        max((c for c in verticals if c.size == 3), key=lambda c: c.lines, default=None),
        min(verticals, key=lambda c: (off_centre(c), -c.lines * c.size), default=None),
        min(
            (c for c in verticals if c.size >= 3),
            key=lambda c: (off_centre(c), -c.lines * c.size),
            default=None,
        ),
    ]
    return [v for n, v in enumerate(picks) if v is not None and v not in picks[:n]]


def _best(options, scores, width: int) -> int:
    """The option chosen: it finds its examples, fires least outside its near-misses, then
    finds most, with bonuses for three or more edges, a vertical identifier and a span across
    the box's ``width`` (pixels), and costs for the centre error and avoidable near-misses."""
    longer = any(s.own and h.size >= 3 for s, (h, _) in zip(scores, options))
    # a two-edge identifier is common: only when no longer one finds the examples, and only
    # when it stays off the clutter
    eligible = [
        i
        for i, (h, _) in enumerate(options)
        if h.size >= 3 or (not longer and scores[i].clutter == 0)
    ] or list(range(len(options)))
    avoidable = _avoidable_near_misses(scores)

    def rank(i: int):
        s = scores[i]
        h, v = options[i]
        # three or more edges, a vertical identifier, and a span across the box's width are
        # each worth up to 1.5 frames found; each pixel of centre error beyond one costs one,
        # each near-miss it fires on that other candidates reject costs half of one
        spans = min(1.0, (h.span[1] - h.span[0]) / width)
        bonus = 1.5 * (h.size >= 3) + 1.5 * (v is not None) + 1.5 * spans
        cost = max(0.0, s.error - 1.0) + 0.5 * avoidable[i]
        return (s.own, -(s.false - sum(s.near.values())), s.finds + bonus - cost, h.size, h.lines)

    return max(eligible, key=rank)


NEAR_MISS_KINDS = ("inverted", "mirrored", "extra feature", "cut short")
"""The kinds of near-miss (:func:`.near_misses.near_miss_frames`), as their labels begin."""


def _avoidable_near_misses(scores) -> list[int]:
    """Per candidate: the detections on near-misses of each kind beyond the fewest that a
    candidate finding its examples has on that kind (what it could have rejected), summed."""
    finding = [s for s in scores if s.own] or scores
    out = [0] * len(scores)
    for kind in NEAR_MISS_KINDS:

        def on(s, kind=kind) -> int:
            return sum(n for label, n in s.near.items() if label.startswith(kind))

        fewest = min((on(s) for s in finding), default=0)
        for i, s in enumerate(scores):
            out[i] += max(0, on(s) - fewest)
    return out


def _unrejected(scores, best: int) -> tuple[str, ...]:
    """One line per kind of near-miss that the chosen candidate ``best`` fires on: which
    near-misses, and why (no candidate that finds its examples rejects them all, or those
    that do fare worse)."""
    out = []
    finding = [s for s in scores if s.own] or scores
    for kind in NEAR_MISS_KINDS:
        labels = [label for label in scores[best].near if label.startswith(kind)]
        fired = [label[len(kind) + 1 :] or label for label in labels if scores[best].near[label]]
        if not fired:
            continue
        fewest = min(sum(bool(s.near[label]) for label in labels) for s in finding)
        head = f"the taught target fires on the example {kind} ({', '.join(fired)}): "
        if not fewest:
            out.append(head + "the candidates that reject it miss more often or fire elsewhere")
            continue
        out.append(
            head + f"no candidate rejects every {kind} near-miss (each fires on {fewest} or "
            f"more of the {len(labels)}): {_why(kind, fired)}"
        )
    return tuple(out)


def _why(kind: str, fired: list[str]) -> str:
    """Why the near-misses ``fired`` of ``kind`` pass: what the identifiers' lines miss."""
    if kind == "inverted":
        return "the inverted mark carries edges of the same order and spacing"
    if kind == "mirrored":
        return "the mark reads nearly the same mirrored"
    if kind == "cut short":
        return "the identifiers' lines do not reach the cut part of the box"
    sides = {f.split("-")[0] for f in fired}
    levels = {f.split("-")[-1] for f in fired}
    if len(levels) == 1 and len(sides) > 1:
        (level,) = levels
        return (
            f"the identifiers' rows cross one row of the mark, and a feature beside its {level} "
            "row is on none of them"
        )
    if len(sides) == 1:
        return f"the identifiers' rows do not span the box's {sides.pop()} edge"
    return "the extra feature lies beside the mark's edges, off the identifiers' lines"


def _target(
    name: str,
    horizontal: _Candidate,
    vertical: _Candidate | None,
    bands: list[ExampleBand],
    description: str,
    box: tuple[int, int, int, int],
) -> Target:
    """A candidate target: the horizontal identifier, the vertical one with the local-area
    margin that holds its finds around the horizontal find, +25%, and the example's bands
    around the horizontal find (:func:`.bands.band_checks`)."""
    verticals: tuple[Identifier, ...] = ()
    if vertical is not None:
        fx0, fx1, fy0, fy1 = horizontal.span
        vy0, vy1, vx0, vx1 = vertical.span
        width = max(fx1 - fx0, 1.0)
        need_x = max(fx0 - vx0, vx1 - fx1, 0.0) / width
        need_y = max(fy0 - vy0, vy1 - fy1, 0.0) / width
        margin = round(max(0.5, need_x + 0.25, need_y + 0.25), 2)
        v = vertical.identifier
        verticals = (Identifier(v.edges, v.step, v.min_lines, v.exclusive, margin),)
    x0, y0, x1, y1 = box
    return Target(
        name=name,
        horizontal=(horizontal.identifier,),
        vertical=verticals,
        geometry=Geometry(),
        description=description or f"taught from a {x1 - x0} x {y1 - y0} px example",
        source="",
        bands=band_checks(bands, horizontal.span),
    )
