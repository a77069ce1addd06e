"""Recognition of targets in a frame: horizontal scan, vertical verification, decision (§5.2).

:meth:`Recognizer.recognize` takes the steps of thesis Fig. 5.6 and §7.1.2, one function each:

1. convert the frame to log gray levels (:meth:`~vislandmark.extraction.LogTable.apply`);
2. extract the edges along rows, once for all targets
   (:func:`~vislandmark.extraction.extract_edges`);
3. match every horizontal identifier on every line at once
   (:func:`~vislandmark.matching.match_identifiers`);
4. group the per-line finds whose outer edges sit at the same place on neighbouring lines into
   clusters, the candidates, and refine their boxes
   (:func:`~vislandmark.recognition.clustering.clusters`,
   :func:`~vislandmark.recognition.clustering.refine`);
5. apply the vertical identifiers to the columns of the candidates' local areas only
   (:func:`~vislandmark.recognition.vertical.vertical_evidence`);
6. check the geometry, merge the finds of one target on one place, mark where two targets
   fire on one place, and sort: the detections, best first
   (:func:`~vislandmark.recognition.decision.decide`).

Each step takes the recognizer's engine and runs its NumPy code or its compiled kernels.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .._engine import resolve_engine, warm_up
from .._validate import check_int, check_number, check_roi, check_type
from ..extraction.areas import area_edges
from ..extraction.edges import extract_edges
from ..extraction.logtable import LogTable
from ..matching.match import IdentifierTable, match_identifiers
from ..targets import Target, parse_target
from .bands import BandTables, failing_bands
from .clustering import Candidates, ClusterParams, clusters, refine
from .decision import THESIS_PIXEL_ASPECT, Detection, decide
from .explain import Explanation, explain
from .vertical import vertical_evidence

STAGES = ("log", "edges_rows", "matching", "clustering", "edges_cols", "vertical", "decision")
"""The stages timed in :attr:`Recognition.timings`: the log table; the edges along the rows;
matching the horizontal identifiers; clustering their finds into candidates (with the sub-pixel
boxes); the edges along the columns of the candidates' local areas; the vertical identifiers
matched, clustered and looked up there; the geometry checks, merging the finds on one
place, the conflicts and the order."""


@dataclass(frozen=True)
class Recognition:
    """The result of :meth:`Recognizer.recognize` on one frame.

    Attributes
    ----------
    detections : list of Detection
        Best first: more lines first, then by target name and position.
    shape : (int, int)
        (H, W) of the frame.
    dark_fraction : float
        Fraction of the frame under the table's floor (too dark to measure, §4.1).
    timings : dict
        Milliseconds per stage (``STAGES``) and ``total``.
    """

    detections: list[Detection]
    shape: tuple[int, int]
    dark_fraction: float
    timings: dict[str, float] = field(default_factory=dict)

    def to_json(
        self, image: str, elapsed_ms: float, *, frame: int | None = None, stamp: float | None = None
    ) -> dict:
        """The detection JSON line of one image, as an object: image, width, height, detections
        (:meth:`Detection.to_json`) and ``elapsed_ms``, the time it took in milliseconds
        (rounded to 0.001); see ``docs/formats.md``, *The detection JSON line*. A stream's
        frame also carries ``frame`` (its index) and ``stamp`` (seconds, rounded to 1 µs),
        after ``image``."""
        height, width = self.shape
        out: dict = {"image": str(image)}
        if frame is not None:
            out["frame"] = int(frame)
        if stamp is not None:
            out["stamp"] = round(float(stamp), 6)
        out.update(
            width=width,
            height=height,
            detections=[d.to_json() for d in self.detections],
            elapsed_ms=round(elapsed_ms, 3),
        )
        return out


class Recognizer:
    """Recognise a set of targets in frames.

    Parameters
    ----------
    targets : sequence of Target
        What to look for (:func:`~vislandmark.targets.load_target`,
        :func:`~vislandmark.targets.builtin_targets`).
    table : LogTable, optional
        Reading to log level conversion; the thesis's table by default.
    threshold : int
        Differential threshold, log levels (thesis 40, §4.2.1).
    min_contrast : float
        Smallest ΔB an edge needs to be kept, log levels.
    cluster : ClusterParams
        Grouping of per-line finds.
    pixel_aspect : float
        The camera's pixels' width over their height, fy / fx (> 0): how a mark rolled in
        its plane shows in the frame, for the anchor of a rolled mark. The thesis's camera's
        by default (about 1.252: its digitised pixels are not square); 1.0 for square pixels.
    engine : {"auto", "numpy", "numba"}
        Who runs the sparse stages: compiled kernels (the ``fast`` extra), NumPy, or the
        kernels when Numba is installed. The detections are the same.

    Examples
    --------
    >>> import vislandmark as vl
    >>> rec = vl.Recognizer([vl.builtin_target("wang-two-bar")])
    >>> rec.recognize(np.zeros((480, 512), np.uint8)).detections
    []
    """

    def __init__(
        self,
        targets: Sequence[Target],
        *,
        table: LogTable | None = None,
        threshold: int = 40,
        min_contrast: float = 20,
        cluster: ClusterParams | None = None,
        pixel_aspect: float = THESIS_PIXEL_ASPECT,
        engine: str = "auto",
    ) -> None:
        targets = list(targets)
        if not targets or not all(isinstance(t, Target) for t in targets):
            raise TypeError("The parameter `targets` must be a non-empty sequence of Target")
        names = [t.name for t in targets]
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise ValueError(f"The parameter `targets` names {duplicates} more than once")
        check_type(table, "table", LogTable, optional=True)
        self.targets = targets
        self.table = table if table is not None else LogTable.thesis()
        self.threshold = check_int(threshold, "threshold", low=0, high=254)
        self.min_contrast = check_number(min_contrast, "min_contrast", low=0, high=255)
        self.cluster = (
            check_type(cluster, "cluster", ClusterParams, optional=True) or ClusterParams()
        )
        self.pixel_aspect = check_number(pixel_aspect, "pixel_aspect", low=0.1, high=10)
        self.engine = resolve_engine(engine)
        warm_up(self.engine, _probe_kernels, _load_kernels)
        self._horizontal = [
            (t, a) for t, target in enumerate(targets) for a in range(len(target.horizontal))
        ]
        self._rows = IdentifierTable([targets[t].horizontal[a] for t, a in self._horizontal])
        self._vertical = [
            (t, a) for t, target in enumerate(targets) for a in range(len(target.vertical))
        ]
        self._cols = (
            IdentifierTable([targets[t].vertical[a] for t, a in self._vertical])
            if self._vertical
            else None
        )
        self.row_step = math.gcd(*self._rows.step.tolist())
        self.col_step = math.gcd(*self._cols.step.tolist()) if self._cols else 1
        self._vertical_of: dict[int, list[tuple[int, int]]] = {}
        for j, (index, alternative) in enumerate(self._vertical):
            self._vertical_of.setdefault(index, []).append((j, alternative))
        # (vertical identifier, alternative) of each horizontal identifier's target
        self._vertical_of_ident = [self._vertical_of.get(t, []) for t, _ in self._horizontal]
        bands = [BandTables(t.bands) if t.bands else None for t in targets]
        self._bands_of_ident = [bands[t] for t, _ in self._horizontal]

    def explain(
        self, frame: np.ndarray, target: Target, box: Sequence[int] | None = None
    ) -> Explanation:
        """Why ``target`` is (or is not) found in ``frame``: the stage its best candidate
        reaches and the first criterion it fails, with the measured value and the allowed
        range (:func:`vislandmark.recognition.explain.explain`)."""
        return explain(self, frame, target, box)

    def _horizontal_finds(self, log, areas, clock) -> Candidates:
        """The horizontal identifiers' finds in each of ``areas`` (None: the whole frame):
        the rows' edges, their matches and clusters, joined."""
        engine = self.engine
        parts = []
        for area in areas:
            edges = extract_edges(
                log,
                threshold=self.threshold,
                min_contrast=self.min_contrast,
                step=self.row_step,
                roi=area,
                engine=engine,
            )
            clock.stamp("edges_rows")
            matches = match_identifiers(edges, self._rows, engine=engine)
            clock.stamp("matching")
            parts.append(clusters(matches, self._rows, self.cluster, engine=engine))
            clock.stamp("clustering")
        return parts[0] if len(parts) == 1 else Candidates.joined(parts)

    def recognize(
        self, frame: np.ndarray, regions: Sequence[tuple[int, int, int, int]] | None = None
    ) -> Recognition:
        """Find every target in one frame.

        Parameters
        ----------
        frame : ndarray, shape (H, W)
            Grabber readings: uint8 for an 8-bit table, uint16 (0..1023) for a 10-bit one.
        regions : sequence of (x0, y0, x1, y1), optional
            Scan only these regions (predicted from the map and the pose, the thesis's
            feedforward idea, §2.2.3); detections are those whose horizontal find lies in one.

        Returns
        -------
        Recognition
        """
        clock = _Clock()
        engine = self.engine
        log = self.table.apply(frame, engine=engine)
        shape = (int(log.shape[0]), int(log.shape[1]))
        dark = float(np.count_nonzero(log < self.table.floor)) / log.size
        clock.stamp("log")
        candidates = self._horizontal_finds(log, _checked_regions(regions, shape), clock)
        refined = refine(log, candidates, engine=engine)
        clock.stamp("clustering")
        wanted = [
            (k, j, alternative)
            for k, ident in enumerate(candidates.ident)
            for j, alternative in self._vertical_of_ident[ident]
        ]
        vertical = vertical_evidence(
            log,
            refined,
            wanted,
            self._cols,
            threshold=self.threshold,
            min_contrast=self.min_contrast,
            step=self.col_step,
            cluster=self.cluster,
            engine=engine,
            stamp=clock.stamp,
        )
        clock.stamp("vertical")
        checks = [
            (k, self._bands_of_ident[ident])
            for k, ident in enumerate(candidates.ident)
            if self._bands_of_ident[ident] is not None
            and (k in vertical or not self._vertical_of_ident[ident])
        ]
        rejected = failing_bands(
            log,
            refined,
            checks,
            threshold=self.threshold,
            min_contrast=self.min_contrast,
            engine=engine,
        )
        detections = decide(
            candidates,
            refined,
            vertical,
            self.targets,
            self._horizontal,
            pixel_aspect=self.pixel_aspect,
            rejected=rejected,
        )
        clock.stamp("decision")
        return Recognition(detections, shape, dark, clock.timings())


def _checked_regions(regions, shape) -> list:
    """``recognize``'s regions checked against the frame's ``shape``: [None] for the whole
    frame."""
    if regions is None:
        return [None]
    if isinstance(regions, (str, bytes)) or not isinstance(regions, Sequence):
        raise TypeError(
            "The parameter `regions` must be a sequence of (x0, y0, x1, y1), "
            f"got {type(regions).__name__}"
        )
    return [check_roi(r, shape, "regions") for r in regions]


def _probe_kernels() -> None:
    """Call the kernel that every frame calls first: the edges along the rows."""
    log = np.full((1, 16), 60, np.uint8)
    log[0, 8:] = 160
    extract_edges(log, engine="numba")


def _load_kernels() -> None:
    """Compile every kernel of the per-frame path by recognising a small drawn square, so that
    no frame's time includes it."""
    edges = [
        {"direction": "falling", "contrast": [20, 255]},
        {"side": "right", "distance": [3, 40], "direction": "rising", "contrast": [20, 255]},
    ]
    square = parse_target(
        {
            "name": "square",
            "horizontal": {"edges": edges, "min_lines": 2},
            "vertical": {"edges": edges, "min_lines": 2},
        }
    )
    frame = np.full((48, 48), 220, np.uint8)
    frame[14:34, 14:34] = 30
    Recognizer([square], engine="numba").recognize(frame)
    area = np.array([[10, 10, 38, 38]], np.int64)
    area_edges(frame, area, 40, 20.0, 1, engine="numba", direct_pixels=0)  # the large-area path
    ten_bit = LogTable(np.repeat(LogTable.thesis().values, 4))
    ten_bit.apply(np.zeros((2, 2), np.uint16), engine="numba")


class _Clock:
    """Milliseconds spent per stage, summed over repeated stamps."""

    def __init__(self) -> None:
        self._start = self._last = time.perf_counter()
        self._spent = dict.fromkeys(STAGES, 0.0)

    def stamp(self, stage: str) -> None:
        now = time.perf_counter()
        self._spent[stage] += (now - self._last) * 1000.0
        self._last = now

    def timings(self) -> dict[str, float]:
        out = dict(self._spent)
        out["total"] = (time.perf_counter() - self._start) * 1000.0
        return out
