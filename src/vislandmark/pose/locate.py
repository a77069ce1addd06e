"""One frame end to end: detections to bearings, marks and a pose.

:func:`locate` turns the detections' pixels into bearings with the camera, associates them with
the map (from a prior pose, or from the geometry alone when there is none), resects, and with
only one or two marks refines the prior with the filter's bearing update.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from ._stats import chi2_quantile
from .association import associate
from .camera import Camera
from .filter import PoseFilter
from .geometry import (
    DEFAULT_GATE,
    DEFAULT_SIGMA,
    DegenerateGeometry,
    InconsistentBearings,
    Pose,
    _check_sigma,
)
from .marks import Mark, MarkMap
from .solvers import DEFAULT_ALPHA, _fit_subset, resect

MAX_ASSIGNMENTS = 5000
"""Most mark assignments :func:`locate` tries without a prior before refusing."""


@dataclass(frozen=True)
class Location:
    """The outcome of :func:`locate` for one frame.

    Attributes
    ----------
    pose : Pose or None
        The pose, or None when the detections did not determine one (see ``message``).
    bearings : tuple of float
        Each detection's bearing, radians, vehicle frame.
    marks : tuple of (Mark or None)
        The mark each detection was associated with.
    status : tuple of str
        Per detection: ``"used"``, ``"rejected"`` (associated, then dropped by the residual test
        or the gate) or ``"unassociated"``.
    reasons : tuple of str
        Per detection: empty when used, otherwise why not.
    method : str
        ``"resect"``, ``"update"`` (the prior refined by one or two bearings), or ``"none"``.
    message : str
        Empty when a pose was found; otherwise why none.
    """

    pose: Pose | None
    bearings: tuple[float, ...]
    marks: tuple[Mark | None, ...]
    status: tuple[str, ...]
    reasons: tuple[str, ...]
    method: str
    message: str = ""

    @property
    def used(self) -> tuple[int, ...]:
        """Indexes of the detections the pose rests on."""
        return tuple(i for i, s in enumerate(self.status) if s == "used")

    @property
    def rejected(self) -> tuple[int, ...]:
        """Indexes of associated detections dropped as outliers."""
        return tuple(i for i, s in enumerate(self.status) if s == "rejected")

    @property
    def unassociated(self) -> tuple[int, ...]:
        """Indexes of detections with no mark."""
        return tuple(i for i, s in enumerate(self.status) if s == "unassociated")


def locate(
    detections,
    camera: Camera,
    mark_map: MarkMap,
    *,
    prior: Pose | None = None,
    sigma: float = DEFAULT_SIGMA,
    alpha: float = DEFAULT_ALPHA,
    gate: float = DEFAULT_GATE,
) -> Location:
    """The vehicle pose from one frame's detections: bearings, association, resection.

    With a ``prior``: :func:`associate`, then :func:`resect` on three or more associated marks;
    with one or two (or when the resection fails), the prior is refined by gated bearing updates
    as in :class:`PoseFilter` without motion.

    Without a prior: a detection whose target stands at one place on the map (and is detected
    once) is associated with it. Targets at several places, or detected several times, are
    assigned in every way (at most :data:`MAX_ASSIGNMENTS`); each assignment is solved and
    scored by its chi^2, and the best is kept only when it passes the residual test and no other
    does (with only three marks the fit is exact for any assignment, so repeated targets then
    stay ambiguous unless the marks' facing rules assignments out). The chosen assignment is
    then resected with the residual test.

    Parameters
    ----------
    detections : sequence
        Objects with ``.target`` (str) and ``.center`` ((u, v) pixels), such as the
        recognizer's ``Detection``.
    camera : Camera
    mark_map : MarkMap
    prior : Pose, keyword only
    sigma : float, keyword only
        Bearing noise, radians.
    alpha : float, keyword only
        Significance of the residual test.
    gate : float, keyword only
        Association and update gate, chi-square 1 dof.

    Returns
    -------
    Location
    """
    if not isinstance(camera, Camera):
        raise TypeError(f"The parameter `camera` must be a Camera, got {camera!r}")
    if not isinstance(mark_map, MarkMap):
        raise TypeError(f"The parameter `mark_map` must be a MarkMap, got {mark_map!r}")
    if prior is not None and not isinstance(prior, Pose):
        raise TypeError(f"The parameter `prior` must be a Pose, got {prior!r}")
    sigma = _check_sigma(sigma)
    targets, centers = [], []
    for i, d in enumerate(detections):
        target, center = getattr(d, "target", None), getattr(d, "center", None)
        if not isinstance(target, str):
            raise TypeError(f"The parameter `detections[{i}].target` must be a string")
        try:
            u, v = (float(c) for c in center)
        except (TypeError, ValueError):
            raise TypeError(
                f"The parameter `detections[{i}].center` must be (u, v), got {center!r}"
            ) from None
        targets.append(target)
        centers.append((u, v))
    n = len(targets)
    if n == 0:
        return Location(None, (), (), (), (), "none", "no detections")
    uv = np.array(centers)
    bearings = camera.bearings(uv[:, 0], uv[:, 1])
    marks: list[Mark | None] = [None] * n
    reasons = [""] * n
    if prior is not None:
        for a in associate(
            list(zip(targets, bearings.tolist())), mark_map, prior, camera, sigma=sigma, gate=gate
        ):
            marks[a.index], reasons[a.index] = a.mark, a.reason
    else:
        assigned, why = _assign_without_prior(targets, bearings, mark_map, sigma, alpha)
        marks = assigned
        reasons = why
    status = ["unassociated" if m is None else "used" for m in marks]
    chosen = [i for i in range(n) if marks[i] is not None]
    result = dict(bearings=tuple(bearings.tolist()), marks=tuple(marks))
    message = ""
    if len(chosen) >= 3:
        try:
            pose = resect(
                bearings[chosen],
                np.array([marks[i].xy for i in chosen]),
                sigma,
                prior=prior,
                alpha=alpha,
            )
        except (DegenerateGeometry, InconsistentBearings) as exc:
            message = str(exc)
        else:
            for k in pose.rejected:
                status[chosen[k]] = "rejected"
                reasons[chosen[k]] = "dropped by the residual test"
            return Location(
                pose, status=tuple(status), reasons=tuple(reasons), method="resect", **result
            )
    if prior is not None and chosen:
        filt = PoseFilter(prior, gate=gate)
        for i in chosen:
            if not filt.update(float(bearings[i]), marks[i].xy, sigma):
                status[i] = "rejected"
                reasons[i] = f"refused by the gate ({math.sqrt(filt.last.mahalanobis2):.1f} sigma)"
        if filt.accepted:
            return Location(
                filt.pose, status=tuple(status), reasons=tuple(reasons), method="update", **result
            )
    if not message:
        message = (
            f"{len(chosen)} associated mark(s) and no prior: three are needed"
            if prior is None
            else "no associated mark fits the prior"
        )
    status = ["unassociated" if s == "used" else s for s in status]
    reasons = [r or message for r in reasons]
    return Location(
        None, status=tuple(status), reasons=tuple(reasons), method="none", message=message, **result
    )


def _assign_without_prior(targets, bearings, mark_map, sigma, alpha):
    """Mark per detection (or None) and the reasons, from the targets and the geometry alone."""
    n = len(targets)
    marks: list[Mark | None] = [None] * n
    reasons = [""] * n
    groups: dict[str, list[int]] = {}
    for i, t in enumerate(targets):
        groups.setdefault(t, []).append(i)
    options_per_group = []
    for target, dets in groups.items():
        on_map = mark_map.of_target(target)
        if not on_map:
            for i in dets:
                reasons[i] = f"target {target!r} is not on the map"
            continue
        size = min(len(dets), len(on_map))
        options = [
            list(zip(chosen, perm))
            for chosen in itertools.combinations(dets, size)
            for perm in itertools.permutations(on_map, size)
        ]
        options_per_group.append(options)
    count = math.prod(len(o) for o in options_per_group) if options_per_group else 0
    if count == 0:
        return marks, reasons
    if count > MAX_ASSIGNMENTS:
        for group in options_per_group:
            for i, _ in group[0]:
                reasons[i] = f"{count} possible assignments to the map: give a prior"
        return marks, reasons
    if count == 1:
        for i, mark in itertools.chain.from_iterable(g[0] for g in options_per_group):
            marks[i] = mark
        return marks, reasons
    scored = []
    for combo in itertools.product(*options_per_group):
        pairs = sorted(itertools.chain.from_iterable(combo), key=lambda p: p[0])
        if len(pairs) < 3:
            continue
        idx = [i for i, _ in pairs]
        xy = np.array([m.xy for _, m in pairs])
        try:
            fit = _fit_subset(bearings[idx], xy, sigma, None, list(range(len(idx))), None, 30)
        except (DegenerateGeometry, InconsistentBearings):
            continue
        if not all(m.faces(fit.params[0], fit.params[1]) for _, m in pairs):
            continue
        scored.append((fit.chi2, fit.dof, pairs))
    scored.sort(key=lambda s: s[0])
    fitting = [s for s in scored if s[1] == 0 or s[0] <= chi2_quantile(1 - alpha, s[1])]
    involved = sorted({i for g in options_per_group for opt in g for i, _ in opt})
    if len(fitting) == 1:
        for i, mark in fitting[0][2]:
            marks[i] = mark
        return marks, reasons
    why = (
        "no assignment to the map fits the bearings"
        if not fitting
        else f"ambiguous: {len(fitting)} assignments to the map fit the bearings"
    )
    for i in involved:
        reasons[i] = why
    return marks, reasons
