"""What a survey gives back: the new map, every mark's estimate and evidence, and the path.

:class:`SurveyResult` holds the map to write (``result.map.save(path)``), one
:class:`MarkEstimate` per mark the drive measured, the marks left out and why, the sightings
refused as outliers, the poses with their covariances and the odometry's calibration; its
:meth:`~SurveyResult.summary` is the text report and :meth:`~SurveyResult.to_json` the JSON
object (keys in ``docs/formats.md``, *The survey report*).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..pose import Mark, MarkMap, Pose
from .reasons import LeftOutReason

AIM_PARALLAX = math.radians(10.0)
"""Parallax from which a placed mark is held to the survey's accuracy aims, radians."""


@dataclass(frozen=True)
class MarkEstimate:
    """One mark as the survey estimated it.

    Attributes
    ----------
    id, target : str
    x, y : float
        Metres, floor frame.
    height : float or None
        Metres above the floor, when estimated (or known).
    covariance : ndarray, shape (2, 2)
        Of (x, y), m^2, from the graph's marginals.
    height_std : float or None
        Metres.
    parallax : float
        The largest angle between the rays used, radians.
    frames : tuple of int
        The frames whose sightings were used.
    outliers : tuple of int
        The frames whose sighting was refused as an outlier.
    known : bool
        True for a mark of the known map (written unchanged; this is where the drive puts it).
    facing : float or None
        The mark's mean viewing direction, radians counter-clockwise from +x: the circular
        mean of the directions from the mark back to the poses whose sightings were used
        (:func:`~vislandmark.mapping.triangulation.viewing_direction`), which for a wall mark
        seen from in front is its normal; written as the map file's ``facing``.
    """

    id: str
    target: str
    x: float
    y: float
    height: float | None
    covariance: np.ndarray = field(repr=False, compare=False)
    height_std: float | None
    parallax: float
    frames: tuple[int, ...]
    outliers: tuple[int, ...] = ()
    known: bool = False
    facing: float | None = None

    @property
    def std(self) -> tuple[float, float]:
        """The marginal standard deviations of x and y, metres."""
        sx, sy = np.sqrt(np.clip(np.diag(self.covariance), 0.0, None))
        return (float(sx), float(sy))

    @property
    def file_std(self) -> tuple[float, float]:
        """The ``std`` the map file holds: :attr:`std` times sqrt(1 + |r|), r the correlation
        of x and y, so that diag(file_std^2) contains the covariance in every direction."""
        sx, sy = self.std
        r = self.covariance[0, 1] / (sx * sy) if sx > 0 and sy > 0 else 0.0
        k = math.sqrt(1.0 + min(abs(float(r)), 1.0))
        return (sx * k, sy * k)

    def mark(self) -> Mark:
        """The map's mark: position, height, facing, :attr:`file_std` and the frames seen."""
        return Mark(
            self.id,
            self.target,
            self.x,
            self.y,
            self.height,
            facing=self.facing,
            std=self.file_std,
            seen=len(self.frames),
        )


@dataclass(frozen=True)
class LeftOut:
    """A new mark the survey did not place.

    Attributes
    ----------
    mark, target : str
    reason : str
        Why, e.g. ``"parallax 3.2° under 5.0°"``.
    parallax : float
        The largest angle between its rays at the estimated poses, radians.
    frames : tuple of int
        The frames it was seen in.
    code : LeftOutReason
        The reason as a code.
    """

    mark: str
    target: str
    reason: str
    parallax: float
    frames: tuple[int, ...]
    code: LeftOutReason = LeftOutReason.NOT_PLACED


@dataclass(frozen=True)
class Outlier:
    """A sighting the survey refused: it misses its mark by more than the gate.

    Attributes
    ----------
    sighting : int
        Its position in the list given to the survey.
    frame : int
    mark : str
    bearing : float
        Its bearing residual, in units of the bearing noise sigma (signed).
    elevation : float or None
        Its elevation residual in units of the elevation noise, when measured.
    """

    sighting: int
    frame: int
    mark: str
    bearing: float
    elevation: float | None = None


@dataclass(frozen=True)
class SurveyResult:
    """The map a drive surveyed, with how well each mark is known and the evidence.

    Attributes
    ----------
    map : MarkMap
        The known marks unchanged, then every placed mark with its key as id, its target,
        ``x``, ``y``, ``height`` (when estimated), ``std`` (:attr:`MarkEstimate.file_std`) and
        ``seen``. ``map.save(path)`` writes it.
    marks : tuple of MarkEstimate
        Every mark the drive measured: known ones (``known=True``) and placed ones.
    left_out : tuple of LeftOut
    outliers : tuple of Outlier
    stamps : ndarray, shape (N,)
        Seconds.
    poses : ndarray, shape (N, 3)
        Every frame's pose: x, y (metres), heading (radians).
    pose_covariances : ndarray, shape (N, 3, 3)
        Of (x, y, heading) in the floor frame: m^2, m rad, rad^2.
    calibration : dict or None
        ``heading_drift`` and ``heading_drift_std`` (rad / m), ``scale`` and ``scale_std``
        (fraction): the odometry's errors as estimated; None when they were not.
    sigma, elevation_sigma : float
        The bearing and elevation noise used, radians.
    min_parallax : float
        Radians.
    iterations : int
        Levenberg-Marquardt iterations, over all solves.
    notes : tuple of str
        What the survey could not use, e.g. elevations without the camera's mount height.
    placed_covariance : ndarray, shape (3 P, 3 P)
        The joint covariance of the :attr:`placed` marks' (x, y, height), in their order, m^2
        (a mark without a height: that row and column zero); their errors are correlated
        through the poses they were seen from.
    dropped : tuple of DroppedSighting
        The detections the front-end left out because another detection of their frame was
        put on the same mark (:class:`~vislandmark.mapping.keys.DroppedSighting`); empty for
        :func:`~vislandmark.mapping.estimate_map`, whose sightings are given.
    """

    map: MarkMap
    marks: tuple[MarkEstimate, ...]
    left_out: tuple[LeftOut, ...]
    outliers: tuple[Outlier, ...]
    stamps: np.ndarray = field(repr=False, compare=False)
    poses: np.ndarray = field(repr=False, compare=False)
    pose_covariances: np.ndarray = field(repr=False, compare=False)
    calibration: dict | None
    sigma: float
    elevation_sigma: float
    min_parallax: float
    iterations: int
    notes: tuple[str, ...] = ()
    placed_covariance: np.ndarray = field(default=None, repr=False, compare=False)
    dropped: tuple = ()

    @property
    def placed(self) -> tuple[MarkEstimate, ...]:
        """The new marks the survey placed."""
        return tuple(m for m in self.marks if not m.known)

    @property
    def pose_std(self) -> np.ndarray:
        """Standard deviations of x, y (metres) and heading (radians) per frame, (N, 3)."""
        return np.sqrt(np.clip(np.diagonal(self.pose_covariances, axis1=1, axis2=2), 0, None))

    def pose(self, frame: int) -> Pose:
        """Frame ``frame``'s pose with its covariance."""
        x, y, h = self.poses[frame]
        return Pose(float(x), float(y), float(h), self.pose_covariances[frame])

    def summary(self) -> str:
        """The text report: marks placed with their std, frames used and parallax, the known
        marks seen, the marks left out and why, the outliers and the odometry's errors."""
        placed, known = self.placed, [m for m in self.marks if m.known]
        low = [m for m in placed if m.parallax < AIM_PARALLAX]
        aim = math.degrees(AIM_PARALLAX)
        lines = [
            f"survey: {len(self.poses)} frames; {len(placed)} marks placed, {len(known)} known "
            f"marks seen, {len(self.left_out)} left out, {len(self.outliers)} outlying "
            f"sightings, {len(self.dropped)} conflicting detections dropped (bearing noise "
            f"{math.degrees(self.sigma):.2f}°)"
        ]
        if self.calibration is not None:
            c = self.calibration
            lines.append(
                f"odometry: heading drift {math.degrees(c['heading_drift']):+.2f} ± "
                f"{math.degrees(c['heading_drift_std']):.2f} °/m, distance scale "
                f"{100 * c['scale']:+.2f} ± {100 * c['scale_std']:.2f} %"
            )
        if self.marks:
            lines.append(
                f"  {'id':<10} {'target':<16} {'x m':>8} {'y m':>8} {'height m':>8} "
                f"{'std x cm':>8} {'std y cm':>8} {'seen':>5} {'frames':>11} {'parallax °':>10}"
            )
        for m in self.marks:
            sx, sy = m.file_std
            h = "-" if m.height is None else f"{m.height:.3f}"
            span = f"{m.frames[0]}-{m.frames[-1]}" if m.frames else "-"
            tag = (
                "  known" if m.known else (f"  under {aim:g}°" if m.parallax < AIM_PARALLAX else "")
            )
            lines.append(
                f"  {m.id:<10} {m.target:<16} {m.x:8.3f} {m.y:8.3f} {h:>8} {100 * sx:8.1f} "
                f"{100 * sy:8.1f} {len(m.frames):5d} {span:>11} "
                f"{math.degrees(m.parallax):10.1f}{tag}"
            )
        if low:
            lines.append(
                f"{len(low)} placed marks seen from under {aim:g}° of parallax: their range along "
                "the rays is the least certain (see their std)"
            )
        for m in self.left_out:
            lines.append(
                f"left out: {m.mark} ({m.target}, seen in {len(m.frames)} frames): {m.reason}"
            )
        for o in self.outliers:
            what = f"bearing {o.bearing:+.1f} sigma"
            if o.elevation is not None:
                what += f", elevation {o.elevation:+.1f} sigma"
            lines.append(f"outlier: sightings[{o.sighting}], frame {o.frame}, {o.mark}: {what}")
        lines.extend(f"note: {n}" for n in self.notes)
        return "\n".join(lines)

    def to_json(self) -> dict:
        """The report as one JSON object (see ``docs/formats.md``, *The survey report*)."""
        std = self.pose_std
        return {
            "frames": len(self.poses),
            "sigma_deg": math.degrees(self.sigma),
            "elevation_sigma_deg": math.degrees(self.elevation_sigma),
            "min_parallax_deg": math.degrees(self.min_parallax),
            "marks": [_mark_json(m) for m in self.marks],
            "left_out": [
                {
                    "id": m.mark,
                    "target": m.target,
                    "reason": m.reason,
                    "parallax_deg": _round(math.degrees(m.parallax), 3),
                    "seen": len(m.frames),
                    "frames": list(m.frames),
                }
                for m in self.left_out
            ],
            "outliers": [
                {
                    "sighting": o.sighting,
                    "frame": o.frame,
                    "id": o.mark,
                    "bearing_sigma": _round(o.bearing, 3),
                    "elevation_sigma": None if o.elevation is None else _round(o.elevation, 3),
                }
                for o in self.outliers
            ],
            "odometry": None
            if self.calibration is None
            else {
                "heading_drift_deg_per_m": math.degrees(self.calibration["heading_drift"]),
                "heading_drift_std_deg_per_m": math.degrees(self.calibration["heading_drift_std"]),
                "scale": self.calibration["scale"],
                "scale_std": self.calibration["scale_std"],
            },
            "poses": [
                {
                    "frame": i,
                    "stamp": float(self.stamps[i]),
                    "x": _round(p[0], 5),
                    "y": _round(p[1], 5),
                    "heading_deg": _round(math.degrees(p[2]), 4),
                    "std": {
                        "x": _round(s[0], 5),
                        "y": _round(s[1], 5),
                        "heading_deg": _round(math.degrees(s[2]), 4),
                    },
                }
                for i, (p, s) in enumerate(zip(self.poses, std))
            ],
            "dropped": [
                {
                    "frame": s.frame,
                    "id": s.mark,
                    "detection": s.detection,
                    "kept": s.kept,
                    "reason": s.reason.value,
                }
                for s in self.dropped
            ],
            "iterations": self.iterations,
            "notes": list(self.notes),
        }


def _mark_json(m: MarkEstimate) -> dict:
    sx, sy = m.std
    fx, fy = m.file_std
    return {
        "id": m.id,
        "target": m.target,
        "known": m.known,
        "x": _round(m.x, 5),
        "y": _round(m.y, 5),
        "height": None if m.height is None else _round(m.height, 5),
        "std": [_round(fx, 5), _round(fy, 5)],
        "marginal_std": [_round(sx, 5), _round(sy, 5)],
        "correlation": _round(float(m.covariance[0, 1] / (sx * sy)), 4) if sx * sy > 0 else 0.0,
        "height_std": None if m.height_std is None else _round(m.height_std, 5),
        "facing_deg": None if m.facing is None else _round(math.degrees(m.facing), 3),
        "seen": len(m.frames),
        "parallax_deg": _round(math.degrees(m.parallax), 3),
        "frames": list(m.frames),
        "outliers": list(m.outliers),
    }


def _round(value: float, digits: int) -> float:
    return round(float(value), digits)
