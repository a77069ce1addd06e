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
   dimmed (×0.3) and rolled (±10°), and on clutter frames of the simulator
   (:func:`clutter_frames`); the one found most often with the fewest false detections wins,
   three or more edges preferred;
4. the vertical identifier comes from the columns of the box in the same way, and the
   target's ``anchor`` puts the detection's centre at the box's centre.

:class:`Teaching` holds the target and its table of finds and false detections.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from . import synth
from ._validate import MAX_PIXELS, check_box, check_image, check_int, check_number
from .extraction.edges import Edges, extract_edges
from .extraction.logtable import LogTable
from .matching.match import match_identifier
from .recognition.recognizer import Recognizer
from .targets import EdgeSpec, Geometry, Identifier, Target

MIN_BOX = 9
"""Smallest box side, pixels: the contrast window of eq. 4-7 needs 9."""
SCALES = (0.5, 0.75, 1.5)
"""Scales each example is tried at (the mark from 2, 1.33 and 0.67 times its distance)."""
LIGHTS = (0.3,)
"""Light factors each example is tried at."""
ROLLS = (-10.0, 10.0)
"""In-plane rotations each example is tried at, degrees counter-clockwise."""
CLUTTER_FRAMES = 8
"""Clutter frames every candidate is tried on."""
STEADY = 3
"""Pixels an edge may move from its median position across the lines of a pattern."""


@dataclass(frozen=True)
class TeachMargins:
    """How far the taught allowances reach beyond what the examples show.

    Attributes
    ----------
    scale : (float, float)
        Image scale range relative to the example the target must cover (distance allowance
        l1·scale); (0.45, 3.5) covers from 0.3 to 2.2 times the example's distance.
    contrast : float
        Log levels added on each side of the contrasts seen (a change of light leaves a log
        difference unchanged; blur at a smaller scale lowers it).
    contrast_ratio : float
        The lower contrast bound is at most this fraction of the smallest seen.
    level : float
        Log levels added on each side of the relative levels seen.
    ratio : float
        Relative widening of the distance ratios seen.
    slack : float
        Px of eq. 5-8 written into the file, pixels.
    max_edges : int
        Most edges a candidate identifier has (the thesis used up to four).
    """

    scale: tuple[float, float] = (0.45, 3.5)
    contrast: float = 20.0
    contrast_ratio: float = 0.6
    level: float = 12.0
    ratio: float = 0.15
    slack: float = 3.0
    max_edges: int = 5


@dataclass(frozen=True)
class Trial:
    """How a taught target does on one kind of frame.

    Attributes
    ----------
    label : str
        ``"example 1"``, ``"scaled x0.5"``, ``"light x0.3"``, ``"roll -10"``, ``"clutter"``.
    frames : int
        Frames of this kind.
    found : int
        Frames on which the target was found inside the (moved) box; 0 for clutter.
    false : int
        Detections elsewhere: outside the box, or anywhere on a clutter frame.
    error : float or None
        Largest distance from a find's centre to the box's centre, pixels; None without finds.
    expected : bool
        Whether the frames show the mark (False for clutter).
    """

    label: str
    frames: int
    found: int
    false: int
    error: float | None
    expected: bool = True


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
    """

    target: Target
    trials: tuple[Trial, ...]
    candidates: int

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
        """The trials as a table: frames, finds, false detections, centre error (pixels)."""
        rows = [f"  {'frames':<14} {'n':>3} {'found':>6} {'false':>6} {'centre error':>13}"]
        for t in self.trials:
            found = f"{t.found}/{t.frames}" if t.expected else "-"
            error = f"{t.error:.2f} px" if t.error is not None else "-"
            rows.append(f"  {t.label:<14} {t.frames:>3} {found:>6} {t.false:>6} {error:>13}")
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
    logs = [table.apply(frame) for frame, _ in checked]
    rows = [
        extract_edges(log, "rows", threshold, min_contrast, roi=box)
        for log, (_, box) in zip(logs, checked)
    ]
    cols = [
        extract_edges(log, "cols", threshold, min_contrast, roi=box)
        for log, (_, box) in zip(logs, checked)
    ]

    horizontal = _candidates(rows, margins, min_lines=4)
    if not horizontal:
        x0, y0, x1, y1 = checked[0][1]
        raise ValueError(
            f"no edge sequence repeats on 3 or more rows of the box {(x0, y0, x1, y1)}: "
            f"found {len(rows[0])} edges; draw the box across the mark, or lower --threshold"
        )
    verticals = _candidates(cols, margins, min_lines=3)
    # the vertical options: the longest well-repeated sequence, the most repeated one, and
    # one of three edges
    picks = [
        max(verticals, key=lambda c: (c.lines * c.size**2, c.size), default=None),
        max(verticals, key=lambda c: (c.lines, c.size), default=None),
        max((c for c in verticals if c.size == 3), key=lambda c: c.lines, default=None),
    ]
    chosen_verticals = [v for n, v in enumerate(picks) if v is not None and v not in picks[:n]]
    options = []
    for h in horizontal:
        options.append((h, None))
        options += [(h, v) for v in chosen_verticals]
    targets = [
        _target(f"{name}#{i}", h, v, description, checked[0][1]) for i, (h, v) in enumerate(options)
    ]
    trials = _trial_frames(checked, table, clutter)
    recognizer = Recognizer(targets, table=table, threshold=threshold, min_contrast=min_contrast)
    scores = _score(recognizer, [t.name for t in targets], trials)

    def rank(i: int):
        own, false, finds = scores[i]
        h, v = options[i]
        # three or more edges, and a vertical identifier, are each worth 1.5 frames found
        bonus = 1.5 * (h.size >= 3) + 1.5 * (v is not None)
        return (own, -false, finds + bonus, h.size, h.lines)

    best = max(range(len(options)), key=rank)
    chosen = _anchored(targets[best], name, recognizer, trials)
    final = Recognizer([chosen], table=table, threshold=threshold, min_contrast=min_contrast)
    return Teaching(chosen, _report(final, trials), len(options))


@dataclass(frozen=True, eq=False)
class _Candidate:
    """A candidate identifier: its edges' directions in line order, the identifier, the lines
    that carry it (of all examples) and its span on the first example's lines."""

    directions: tuple[int, ...]
    identifier: Identifier
    lines: int
    span: tuple[float, float, float, float]

    @property
    def size(self) -> int:
        return len(self.directions)


def _candidates(edges: list[Edges], margins: TeachMargins, *, min_lines: int) -> list[_Candidate]:
    """Every run of 2 to ``max_edges`` consecutive edges of the sequences that repeat on the
    first example's lines, measured on every line of every example that carries it."""
    templates = {}
    for directions, positions in _patterns(edges[0]):
        k = len(directions)
        for a in range(k):
            for b in range(a + 2, min(k, a + margins.max_edges) + 1):
                key = (directions[a:b], tuple(np.round(positions[a:b] / 2).astype(int).tolist()))
                templates.setdefault(key, (directions[a:b], positions[a:b]))
    out = []
    for directions, positions in templates.values():
        first = _measure(edges[0], directions, positions)
        if first[0].shape[0] < 3:
            continue
        identifier = _identifier(directions, *first[1:], margins, min_lines)
        if identifier is None:
            continue
        pooled = [first]
        for other in edges[1:]:
            pooled.append(_measure_like(other, identifier, directions))
        stacked = [np.concatenate([p[i] for p in pooled]) for i in range(4)]
        if len(pooled) > 1:
            identifier = _identifier(directions, *stacked[1:], margins, min_lines)
            if identifier is None:
                continue
        lines, pos = first[0], first[1]
        span = (float(pos.min()), float(pos.max()), float(lines.min()), float(lines.max()))
        out.append(_Candidate(directions, identifier, int(stacked[0].shape[0]), span))
    out.sort(key=lambda c: -c.lines * c.size)
    return out[:48]


def _patterns(edges: Edges) -> list[tuple[tuple[int, ...], np.ndarray]]:
    """(directions, median positions) of each edge sequence found, with every edge within
    :data:`STEADY` pixels of its median position, on 3 or more lines."""
    lines, start = np.unique(edges.line, return_index=True)
    stop = np.append(start[1:], len(edges)).astype(int)
    groups: dict[tuple[int, ...], list[int]] = {}
    for a, b in zip(start.tolist(), stop.tolist()):
        if b - a >= 2:
            groups.setdefault(tuple(edges.direction[a:b].tolist()), []).append(a)
    out = []
    for directions, firsts in groups.items():
        if len(firsts) < 3:
            continue
        index = np.asarray(firsts)[:, None] + np.arange(len(directions))
        pos = edges.pos[index].astype(float)
        steady = np.all(np.abs(pos - np.median(pos, axis=0)) <= STEADY, axis=1)
        if steady.sum() >= 3:
            out.append((directions, np.median(pos[steady], axis=0)))
    return out


def _measure(edges: Edges, directions: tuple[int, ...], positions: np.ndarray):
    """(lines, pos, contrast, level) of the lines carrying the edges ``directions`` within
    :data:`STEADY` pixels of ``positions``, with no other edge between them; the arrays are
    (L, m), the edges in line order."""
    m = len(directions)
    lines = np.unique(edges.line)
    row = np.searchsorted(lines, edges.line)
    index = np.full((lines.shape[0], m), -1, np.intp)
    for j in range(m):
        distance = np.abs(edges.pos - positions[j])
        near = np.flatnonzero((edges.direction == directions[j]) & (distance <= STEADY))
        near = near[np.lexsort((distance[near], row[near]))]
        rows, first = np.unique(row[near], return_index=True)
        index[rows, j] = near[first]
    full = (index >= 0).all(axis=1)
    index, lines = index[full], lines[full]
    return _gathered(edges, lines, index)


def _measure_like(edges: Edges, identifier: Identifier, directions: tuple[int, ...]):
    """:func:`_measure` on another example: the lines where ``identifier``, with its contrast,
    level and distance allowances opened, finds the same sequence (one find per line)."""
    loose = []
    for spec in identifier.edges:
        loose.append(
            EdgeSpec(
                direction=spec.direction,
                contrast=(0.0, 255.0),
                side=spec.side,
                distance=None if spec.distance is None else (2.0, float(edges.line_length)),
                ratio=None if spec.ratio is None else (spec.ratio[0] * 0.7, spec.ratio[1] * 1.4),
                slack=spec.slack,
            )
        )
    found = match_identifier(
        edges, Identifier(tuple(loose), step=1, min_lines=1, exclusive=True), engine="numpy"
    )
    lines, first = np.unique(found.line, return_index=True)
    index = found.index[first]
    index = np.take_along_axis(index, np.argsort(edges.pos[index], axis=1), axis=1)
    if index.shape[0] and tuple(edges.direction[index[0]].tolist()) != directions:
        return _gathered(edges, lines[:0], index[:0])
    return _gathered(edges, lines, index)


def _gathered(edges: Edges, lines: np.ndarray, index: np.ndarray):
    pos = edges.pos[index].astype(float)
    ordered = np.all(np.diff(pos, axis=1) > 0, axis=1) if pos.shape[0] else np.ones(0, bool)
    if pos.shape[0]:
        base = edges.key[index[:, 0]] - edges.pos[index[:, 0]]
        inside = np.searchsorted(edges.key, base + edges.pos[index[:, -1]], side="right")
        inside -= np.searchsorted(edges.key, base + edges.pos[index[:, 0]], side="left")
        ordered &= inside == index.shape[1]
    index = index[ordered]
    return (
        lines[ordered],
        pos[ordered],
        edges.contrast[index].astype(float),
        edges.level[index].astype(float),
    )


def _identifier(
    directions: tuple[int, ...],
    pos: np.ndarray,
    contrast: np.ndarray,
    level: np.ndarray,
    margins: TeachMargins,
    min_lines: int,
) -> Identifier | None:
    """The identifier of the measured edges (columns of the (L, m) arrays, in line order):
    the most robust edge is the primary, its stronger neighbour the second, the rest by
    distance; allowances from the spread over the lines and ``margins``."""
    k = len(directions)
    gap = np.median(np.diff(pos, axis=1), axis=0)
    room = np.minimum(np.r_[np.inf, gap], np.r_[gap, np.inf])
    spacing = float(np.median(gap))

    def robustness(j: int) -> float:
        """Contrast, less where a neighbouring edge is near enough to blur into this one."""
        return float(np.median(contrast[:, j]) * min(1.0, room[j] / spacing))

    primary = max(range(k), key=robustness)
    second = max((j for j in (primary - 1, primary + 1) if 0 <= j < k), key=robustness)
    l1 = np.abs(pos[:, second] - pos[:, primary])
    if np.any(l1 < 1):
        return None
    others = sorted(
        (j for j in range(k) if j not in (primary, second)),
        key=lambda j: np.median(np.abs(pos[:, j] - pos[:, primary])),
    )
    specs = []
    for rank, j in enumerate([primary, second, *others]):
        c = contrast[:, j]
        c_lo = max(0.0, min(c.min() - margins.contrast, c.min() * margins.contrast_ratio))
        c_hi = min(255.0, c.max() + margins.contrast)
        spec = {"direction": int(directions[j]), "contrast": (round(c_lo, 1), round(c_hi, 1))}
        if rank >= 1:
            rel = level[:, j] - level[:, primary]
            spec["side"] = 1 if j > primary else -1
            spec["level"] = (
                round(float(rel.min() - margins.level), 1),
                round(float(rel.max() + margins.level), 1),
            )
        if rank == 1:
            spec["distance"] = (
                float(max(2, math.floor(l1.min() * margins.scale[0]))),
                float(math.ceil(l1.max() * margins.scale[1])),
            )
        elif rank >= 2:
            ratio = np.abs(pos[:, j] - pos[:, primary]) / l1
            spec["ratio"] = (
                round(float(ratio.min() * (1 - margins.ratio)), 3),
                round(float(ratio.max() * (1 + margins.ratio)), 3),
            )
            spec["slack"] = margins.slack
        specs.append(EdgeSpec(**spec))
    return Identifier(
        edges=tuple(specs), step=1, min_lines=min(min_lines, pos.shape[0]), exclusive=True
    )


def _target(
    name: str,
    horizontal: _Candidate,
    vertical: _Candidate | None,
    description: str,
    box: tuple[int, int, int, int],
) -> Target:
    """A candidate target: the horizontal identifier, and the vertical one with the local-area
    margin that holds its finds around the horizontal find, +25%."""
    verticals: tuple[Identifier, ...] = ()
    if vertical is not None:
        fx0, fx1, fy0, fy1 = horizontal.span
        vy0, vy1, vx0, vx1 = vertical.span
        width, height = max(fx1 - fx0, 1.0), max(fy1 - fy0 + 1, 1.0)
        need_x = max(fx0 - vx0, vx1 - fx1, 0.0) / width
        need_y = max(fy0 - vy0, vy1 - fy1, 0.0) / min(width, height)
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
    )


@dataclass(frozen=True, eq=False)
class _Frame:
    """A trial frame: its kind, the readings, and where the mark's box went (None: clutter)."""

    label: str
    image: np.ndarray
    box: tuple[float, float, float, float] | None


def _trial_frames(examples, table: LogTable, clutter: int) -> list[_Frame]:
    """Each example as it is, scaled, dimmed and rolled, with its box moved along; then the
    clutter frames."""
    out = []
    for n, (frame, (x0, y0, x1, y1)) in enumerate(examples, start=1):
        out.append(_Frame(f"example {n}", frame, (x0, y0, x1, y1)))
        for s in SCALES:
            # pixel centres move as (x + 0.5)·s − 0.5
            box = tuple((v * s) for v in (x0, y0, x1, y1))
            out.append(_Frame(f"scaled x{s:g}", scaled_frame(frame, s), box))
        for k in LIGHTS:
            out.append(_Frame(f"light x{k:g}", dim_frame(frame, table, k), (x0, y0, x1, y1)))
        centre = ((x0 + x1 - 1) / 2, (y0 + y1 - 1) / 2)
        for angle in ROLLS:
            rotation = cv2.getRotationMatrix2D(centre, angle, 1.0)
            corners = np.array([[x0, y0, 1], [x1, y0, 1], [x1, y1, 1], [x0, y1, 1]], float)
            moved = corners @ rotation.T
            box = (*moved.min(axis=0), *moved.max(axis=0))
            out.append(_Frame(f"roll {angle:+g}", rolled_frame(frame, angle, centre), box))
    bits = 10 if examples[0][0].dtype == np.uint16 else 8
    out += [_Frame("clutter", image, None) for image in clutter_frames(clutter, bits=bits)]
    return out


def _inside(center: tuple[float, float], box) -> bool:
    """Whether a centre (pixel coordinates) lies on the pixels of a half-open box."""
    return box[0] - 0.5 <= center[0] <= box[2] - 0.5 and box[1] - 0.5 <= center[1] <= box[3] - 0.5


def _score(recognizer: Recognizer, names: list[str], frames: list[_Frame]):
    """Per target of ``recognizer``: (found on every example frame with nothing outside its
    box, false detections on all frames, frames found on)."""
    which = {name: i for i, name in enumerate(names)}
    own = np.ones(len(names), bool)
    false = np.zeros(len(names), int)
    finds = np.zeros(len(names), int)
    for frame in frames:
        found = np.zeros(len(names), bool)
        wrong = np.zeros(len(names), int)
        for det in recognizer.recognize(frame.image).detections:
            i = which[det.target]
            if frame.box is not None and _inside(det.center, frame.box):
                found[i] = True
            else:
                wrong[i] += 1
        false += wrong
        if frame.box is not None:
            finds += found
        if frame.label.startswith("example"):
            own &= found & (wrong == 0)
    return [(bool(o), int(f), int(n)) for o, f, n in zip(own, false, finds)]


def _report(recognizer: Recognizer, frames: list[_Frame]) -> tuple[Trial, ...]:
    """The trials of the recognizer's one target, one per kind of frame, in order."""
    kinds: dict[str, list] = {}
    for frame in frames:
        row = kinds.setdefault(frame.label, [0, 0, 0, None, frame.box is not None])
        row[0] += 1
        best = None
        for det in recognizer.recognize(frame.image).detections:
            if frame.box is not None and _inside(det.center, frame.box):
                cx = (frame.box[0] + frame.box[2] - 1) / 2
                cy = (frame.box[1] + frame.box[3] - 1) / 2
                error = math.hypot(det.center[0] - cx, det.center[1] - cy)
                best = error if best is None else min(best, error)
            else:
                row[2] += 1
        if best is not None:
            row[1] += 1
            row[3] = best if row[3] is None else max(row[3], best)
    return tuple(
        Trial(label, n, found if expected else 0, false, error, expected)
        for label, (n, found, false, error, expected) in kinds.items()
    )


def _anchored(target: Target, name: str, recognizer: Recognizer, frames: list[_Frame]) -> Target:
    """The chosen target under its own name, its anchor the mean place of the box's centre in
    the extent of its finds on the examples, scaled and dimmed (not rolled: a turned extent is
    larger)."""
    fractions = []
    for frame in frames:
        if frame.box is None or frame.label.startswith("roll"):
            continue
        x0, y0, x1, y1 = frame.box
        centre = ((x0 + x1 - 1) / 2, (y0 + y1 - 1) / 2)
        for det in recognizer.recognize(frame.image).detections:
            e = det.extent
            if det.target == target.name and _inside(det.center, frame.box):
                width, height = max(e[2] - e[0], 1e-6), max(e[3] - e[1], 1e-6)
                fractions.append(((centre[0] - e[0]) / width, (centre[1] - e[1]) / height))
                break
    anchor = tuple(round(float(v), 4) for v in np.mean(fractions, axis=0)) if fractions else None
    return dataclasses.replace(
        target, name=name, anchor=anchor if anchor is not None else target.anchor
    )


def clutter_frames(count: int, *, start: int = 0, bits: int = 8) -> list[np.ndarray]:
    """Frames of the simulator that show no mark: the clutter room seen from varied places,
    headings, heights and tilts, and walls hung with random posters, boxes, doors, windows,
    panels and lines at 1.5 to 5 m, under varied light.

    Parameters
    ----------
    count : int
        Frames, 0 to 10000.
    start : int
        Index of the first frame: frame i is the same whatever ``count`` is.
    bits : {8, 10}
        Grabber depth.

    Returns
    -------
    list of ndarray, shape (480, 512)
    """
    count = check_int(count, "count", low=0, high=10_000)
    start = check_int(start, "start", low=0)
    room, view, _ = synth.lab_scene("clutter")
    out = []
    for i in range(start, start + count):
        rng = np.random.default_rng(7919 + i)
        light = float(rng.uniform(0.35, 1.3))
        tilt = math.radians(float(rng.uniform(-8, 8)))
        if i % 2 == 0:
            where = synth.Viewpoint(
                view.x + float(rng.uniform(-2.0, 1.5)),
                view.y + float(rng.uniform(-2.0, 1.2)),
                view.heading + math.radians(float(rng.uniform(-45, 45))),
                float(rng.uniform(0.5, 1.6)),
                tilt=tilt,
            )
            scene = room
        else:
            where = synth.Viewpoint(0.0, 0.0, 0.0, 1.0, tilt=tilt)
            scene = _clutter_wall(rng)
        out.append(synth.render(scene, where, illumination=light, bits=bits, seed=i).image)
    return out


def _clutter_wall(rng: np.random.Generator) -> synth.Scene:
    """A wall 1.5 to 5 m ahead hung with random clutter objects, one in each cell of a grid
    4 wide and 2 high that they do not overlap."""
    d = float(rng.uniform(1.5, 5.0))
    wall = synth.Wall(
        (d, 0.0, 1.5), 180.0, 12.0, 3.0, float(rng.uniform(0.15, 0.8)), seed=int(rng.integers(99))
    )
    cell = 0.25 * d  # a quarter of the view's width at distance d, metres
    objects = []
    for col in range(4):
        for row in range(2):
            if rng.random() < 0.25:
                continue
            kind = str(rng.choice(["poster", "poster", "box", "door", "window", "panel", "line"]))
            w, h = (float(v) for v in rng.uniform(0.3, 0.9, 2) * cell)
            if kind == "line":
                w, h = 0.95 * cell, float(rng.uniform(0.01, 0.08))
            centre = (d - 0.002, (1.5 - col) * cell, 1.0 + (row - 0.5) * 0.75 * cell)
            objects.append(
                synth.Clutter(
                    kind,
                    centre,
                    180.0,
                    w,
                    h,
                    float(rng.uniform(0.05, 0.9)),
                    roll=float(rng.uniform(-10, 10)),
                    seed=int(rng.integers(1000)),
                )
            )
    return synth.Scene((wall,), (), tuple(objects))


def rolled_frame(frame: np.ndarray, angle: float, center: tuple[float, float]) -> np.ndarray:
    """The frame turned by ``angle`` degrees counter-clockwise about ``center`` (u, v pixels),
    the border repeated."""
    frame = check_image(frame, "frame")
    angle = check_number(angle, "angle", low=-360, high=360)
    height, width = frame.shape
    rotation = cv2.getRotationMatrix2D((float(center[0]), float(center[1])), angle, 1.0)
    return cv2.warpAffine(
        frame, rotation, (width, height), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE
    )


def target_yaml(target: Target) -> str:
    """The target as the text of a target file (see ``docs/formats.md``, *The target file*)."""
    lines = [f"name: {target.name}"]
    if target.description:
        lines.append(f"description: {_quote(target.description)}")
    lines.append("horizontal:")
    lines += _identifiers_yaml(target.horizontal, vertical=False)
    if target.vertical:
        lines.append("vertical:")
        lines += _identifiers_yaml(target.vertical, vertical=True)
    if target.geometry.aspect is not None:
        lines += ["geometry:", f"  aspect: {_range(target.geometry.aspect)}"]
    if tuple(target.anchor) != (0.5, 0.5):
        lines.append(f"anchor: {_range(target.anchor)}")
    return "\n".join(lines) + "\n"


def _identifiers_yaml(idents: tuple[Identifier, ...], *, vertical: bool) -> list[str]:
    out = []
    many = len(idents) > 1
    for ident in idents:
        head = "  - " if many else "  "
        body = "    " if many else "  "
        keys = [
            f"step: {ident.step}",
            f"min_lines: {ident.min_lines}",
            f"exclusive: {'true' if ident.exclusive else 'false'}",
        ]
        if vertical:
            keys.append(f"margin: {ident.margin:g}")
        keys.append("edges:")
        out.append(head + keys[0])
        out += [body + k for k in keys[1:]]
        for rank, spec in enumerate(ident.edges):
            fields = []
            if spec.side is not None:
                fields.append(f"side: {'right' if spec.side > 0 else 'left'}")
            if spec.distance is not None:
                fields.append(f"distance: {_range(spec.distance)}")
            if spec.ratio is not None:
                fields.append(f"ratio: {_range(spec.ratio)}")
                fields.append(f"slack: {spec.slack:g}")
            fields.append(f"direction: {'rising' if spec.direction > 0 else 'falling'}")
            fields.append(f"contrast: {_range(spec.contrast)}")
            if spec.level is not None:
                fields.append(f"level: {_range(spec.level)}")
            comment = "  # the primary edge" if rank == 0 else ""
            out.append(f"{body}  - {fields[0]}{comment}")
            out += [f"{body}    {f}" for f in fields[1:]]
    return out


def _range(values) -> str:
    return "[" + ", ".join(f"{v:g}" for v in values) + "]"


def _quote(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def dim_frame(frame: np.ndarray, table: LogTable, factor: float) -> np.ndarray:
    """The frame as the camera would give it with ``factor`` times the light.

    Each reading is taken to its log level by ``table``, shifted by A·log10(factor) (eq. 4-3,
    A = 148 for the thesis's table unless the table knows its own) and taken back to the nearest
    reading with that level. Readings under the table's floor stay as they are.
    """
    factor = check_number(factor, "factor", low=1e-3, high=1e3)
    if not isinstance(table, LogTable):
        raise TypeError(f"The parameter `table` must be a LogTable, got {type(table).__name__}")
    table.apply(frame)  # refuses a frame whose dtype or readings do not suit the table
    slope = table.coefficients[0] if table.coefficients else 148.0
    levels = table.values.astype(float)
    shifted = np.clip(levels + slope * math.log10(factor), 0, 255)
    readings = np.arange(levels.shape[0])
    increasing = np.maximum.accumulate(levels)
    target = np.searchsorted(increasing, shifted, side="left")
    target = np.clip(target, 0, readings[-1])
    target = np.where(levels < table.floor, readings, target)
    lut = target.astype(frame.dtype)
    return lut[frame] if frame.dtype != np.uint8 else cv2.LUT(frame, lut.astype(np.uint8))


def scaled_frame(frame: np.ndarray, scale: float) -> np.ndarray:
    """The frame resized by ``scale`` (the mark seen from 1/scale the distance)."""
    frame = check_image(frame, "frame")
    scale = check_number(scale, "scale", low=0.05, high=20)
    height, width = frame.shape
    size = (max(1, round(width * scale)), max(1, round(height * scale)))
    if size[0] * size[1] > MAX_PIXELS:
        raise ValueError(
            f"The parameter `scale` = {scale:g} would make a {size[0]} x {size[1]} frame; at most "
            f"{MAX_PIXELS} pixels are accepted"
        )
    interpolation = cv2.INTER_AREA if scale < 1 else cv2.INTER_LINEAR
    return cv2.resize(frame, size, interpolation=interpolation)
