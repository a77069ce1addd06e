"""The survey's factor graph: grown stretch by stretch from its anchor, then solved whole.

:class:`SurveyGraph` holds the estimates between solves (every frame's pose, every placed
mark, the odometry's calibration), builds the GTSAM graph of a stretch of frames from them,
solves it (:mod:`~vislandmark.mapping.solver`), refuses outlying sightings and assembles the
:class:`~vislandmark.mapping.result.SurveyResult`. :func:`~vislandmark.mapping.estimate_map`
checks the input and calls it.
"""

from __future__ import annotations

import math

import gtsam
import numpy as np

from ..pose import DegenerateGeometry, MarkMap
from ..pose.geometry import predict_bearings, wrap_angle
from ..tracking.motion import propagate
from .anchor import anchor
from .factors import (
    CALIBRATION_KEY,
    ElevationFactors,
    OdometryFactors,
    RangeFactors,
    height_key,
    mark_key,
    pose_key,
)
from .reasons import LeftOutReason
from .result import LeftOut, MarkEstimate, Outlier, SurveyResult
from .sightings import KNOWN_MARK_STD
from .solver import Problem, SolveError, marginals, optimize
from .triangulation import (
    MIN_RAYS,
    meet_tolerance,
    parallax,
    triangulate,
    viewing_direction,
)

OUTLIER_GATE = 3.0
"""A sighting whose bearing (or elevation) misses by more than this many sigmas is refused."""

HUBER_K = 1.345
"""Huber's k, in sigmas, of the loss of the solves before outliers are refused."""

FIRST_STRETCH = 1.0
"""Metres driven in the first stretch solved from a start pose."""

MAX_OUTLIER_SHARE = 1 / 3
"""A new mark more than this share of whose sightings are outliers is refused."""

REFITS = 3
"""Most rounds of refusing outliers and solving again."""


class SurveyGraph:
    """The estimates of a survey between solves, and the graph built from them.

    Parameters are those of :func:`~vislandmark.mapping.estimate_map`, checked: the stamps,
    the increments ``d``, ``dturn`` and their ``covariance``, the ``tracks``
    (:func:`~vislandmark.mapping.sightings.tracks_of`), the ``known`` map, the ``prior``, the
    camera's ``mount_height`` (or None), the noises, ``min_parallax``, ``max_range``,
    ``calibrate``, the calibration's ``prior_std`` (rad / m, fraction) and the solves'
    ``tolerance``.
    """

    def __init__(
        self,
        *,
        stamps,
        d,
        dturn,
        covariance,
        tracks,
        known,
        prior,
        mount_height,
        sigma,
        elevation_sigma,
        min_parallax,
        max_range,
        calibrate,
        prior_std,
        tolerance,
    ) -> None:
        self.stamps = stamps
        self.n = len(stamps)
        self.d, self.dturn, self.covariance = d, dturn, covariance
        self.driven = np.concatenate([[0.0], np.cumsum(np.abs(d))])
        self.tracks = tracks
        self.known = {m.id: m for m in known.marks} if known is not None else {}
        self.known_map = known
        self.prior = prior
        self.mount_height = mount_height
        self.sigma = sigma
        self.elevation_sigma = elevation_sigma
        self.min_parallax = min_parallax
        self.max_range = max_range
        self.calibrate = calibrate
        self.prior_std = np.asarray(prior_std, dtype=float)
        self.tolerance = tolerance
        self.poses = np.full((self.n, 3), np.nan)
        self.calibration = np.zeros(2)
        self.xy: dict[int, np.ndarray] = {}
        self.z: dict[int, float] = {}
        self.inlier = {j: np.ones(len(t.frames), dtype=bool) for j, t in enumerate(tracks)}
        self.reason: dict[int, tuple[LeftOutReason, str]] = {}
        self.iterations = 0
        self.notes: list[str] = []
        for j, t in enumerate(tracks):
            if t.known:
                mark = self.known[t.mark]
                self.xy[j] = np.array(mark.xy)
        has_elevations = any(np.isfinite(t.elevations).any() for t in tracks)
        if mount_height is None and has_elevations:
            self.notes.append("elevations not used: the camera has no mount_height")

    def run(self) -> SurveyResult:
        """Anchor, grow, solve whole, refuse outliers, solve again; the result."""
        lo, hi = self._start()
        while True:
            self._place_marks(lo, hi)
            self._solve(lo, hi, robust=True)
            if lo == 0 and hi == self.n - 1:
                break
            lo, hi = self._grow(lo, hi)
        if self._place_marks(0, self.n - 1):
            self._solve(0, self.n - 1, robust=True)
        problem = values = None
        for _ in range(REFITS):
            changed = self._refuse_outliers()
            if problem is not None and not changed:
                break
            problem, values = self._solve(0, self.n - 1, robust=False)
        return self._result(problem, values)

    # the anchor and the stretches

    def _start(self) -> tuple[int, int]:
        """The first stretch and its poses: from the prior, or placed by the known marks."""
        if self.prior is not None:
            hi = int(min(np.searchsorted(self.driven, FIRST_STRETCH), self.n - 1))
            self.poses[0] = self.prior.vector
            if hi > 0:
                self.poses[1 : hi + 1] = propagate(
                    self.prior.vector, self.d[:hi], self.dturn[:hi], 0.0, 0.0
                )
            return 0, hi
        dead = np.vstack([np.zeros(3), propagate(np.zeros(3), self.d, self.dturn, 0.0, 0.0)])
        frames, xy, bearings = [], [], []
        for t in self.tracks:
            if t.known:
                frames.append(t.frames)
                xy.append(np.repeat([self.known[t.mark].xy], len(t.frames), axis=0))
                bearings.append(t.bearings)
        found = anchor(
            dead,
            self.driven,
            np.concatenate(frames),
            np.concatenate(xy),
            np.concatenate(bearings),
            meet_tolerance(self.sigma),
        )
        self.poses[found.lo : found.hi + 1] = found.poses
        return found.lo, found.hi

    def _grow(self, lo: int, hi: int) -> tuple[int, int]:
        """The next stretch: each end carried on by the corrected odometry as far again as the
        stretch is long (at least :data:`FIRST_STRETCH` metres, at least one frame)."""
        length = max(self.driven[hi] - self.driven[lo], FIRST_STRETCH)
        new_hi = hi
        if hi < self.n - 1:
            new_hi = int(np.searchsorted(self.driven, self.driven[hi] + length))
            new_hi = min(max(new_hi, hi + 1), self.n - 1)
            self.poses[hi + 1 : new_hi + 1] = propagate(
                self.poses[hi], self.d[hi:new_hi], self.dturn[hi:new_hi], *self.calibration
            )
        new_lo = lo
        if lo > 0:
            new_lo = int(np.searchsorted(self.driven, self.driven[lo] - length, side="right")) - 1
            new_lo = max(min(new_lo, lo - 1), 0)
            self.poses[new_lo:lo] = propagate(
                self.poses[lo],
                self.d[new_lo:lo],
                self.dturn[new_lo:lo],
                *self.calibration,
                backwards=True,
            )
        return new_lo, new_hi

    def _place_marks(self, lo: int, hi: int) -> bool:
        """Triangulate the new marks not yet placed from their rays in frames lo..hi; whether
        any was placed."""
        placed = False
        for j, t in enumerate(self.tracks):
            if t.known or j in self.xy:
                continue
            sel = np.flatnonzero(t.within(lo, hi) & self.inlier[j])
            if len(sel) == 0:
                continue
            poses = self.poses[t.frames[sel]]
            tri = triangulate(
                poses[:, :2],
                poses[:, 2] + t.bearings[sel],
                sigma=self.sigma,
                min_parallax=self.min_parallax,
                max_range=self.max_range,
            )
            if tri.xy is None:
                self.reason[j] = (tri.code, tri.reason)
                continue
            self.xy[j] = tri.xy
            self.inlier[j][sel[~tri.used]] = False
            used = sel[tri.used]
            elevations = t.elevations[used]
            if self.mount_height is not None and np.isfinite(elevations).any():
                rel = tri.xy - self.poses[t.frames[used], :2]
                rho = np.hypot(rel[:, 0], rel[:, 1])
                ok = np.isfinite(elevations)
                self.z[j] = float(self.mount_height + np.median(rho[ok] * np.tan(elevations[ok])))
            self.reason.pop(j, None)
            placed = True
        return placed

    # the graph

    def _build(self, lo: int, hi: int, robust: bool) -> Problem:
        """The factor graph of frames lo..hi and the marks placed, with the current values."""
        graph = gtsam.NonlinearFactorGraph()
        values = gtsam.Values()
        for i in range(lo, hi + 1):
            values.insert(pose_key(i), gtsam.Pose2(*self.poses[i]))
        blocks: list = []
        if hi > lo:
            blocks.append(
                OdometryFactors(
                    lo, self.d[lo:hi], self.dturn[lo:hi], self.covariance[lo:hi], self.calibrate
                )
            )
        if self.calibrate:
            values.insert(CALIBRATION_KEY, self.calibration.copy())
            graph.add(
                gtsam.PriorFactorVector(
                    CALIBRATION_KEY, np.zeros(2), gtsam.noiseModel.Diagonal.Sigmas(self.prior_std)
                )
            )
        if self.prior is not None and lo == 0:
            graph.add(_pose_prior(self.prior))
        noise = gtsam.noiseModel.Isotropic.Sigma(1, self.sigma)
        if robust:
            noise = gtsam.noiseModel.Robust.Create(
                gtsam.noiseModel.mEstimator.Huber.Create(HUBER_K), noise
            )
        marks, heights, fixed = [], [], {}
        elevations: list[tuple[np.ndarray, int, np.ndarray]] = []
        for j, t in enumerate(self.tracks):
            if j not in self.xy:
                continue
            sel = t.within(lo, hi) & self.inlier[j]
            if not sel.any():
                continue
            marks.append(j)
            values.insert(mark_key(j), gtsam.Point2(*self.xy[j]))
            measured = t.elevations[sel]
            has_elevation = self.mount_height is not None and np.isfinite(measured).any()
            if t.known:
                mark = self.known[t.mark]
                std = mark.std if mark.std is not None else (KNOWN_MARK_STD, KNOWN_MARK_STD)
                graph.add(
                    gtsam.PriorFactorPoint2(
                        mark_key(j),
                        gtsam.Point2(mark.x, mark.y),
                        gtsam.noiseModel.Diagonal.Sigmas(np.array(std, dtype=float)),
                    )
                )
                has_elevation = has_elevation and mark.height is not None
                if has_elevation:
                    fixed[j] = mark.height
            elif has_elevation and j in self.z:
                heights.append(j)
                values.insert(height_key(j), np.array([self.z[j]]))
            else:
                has_elevation = False
            mk = mark_key(j)
            for f, b in zip(t.frames[sel], t.bearings[sel]):
                graph.add(gtsam.BearingFactor2D(pose_key(int(f)), mk, gtsam.Rot2(float(b)), noise))
            if has_elevation:
                ok = np.isfinite(measured)
                elevations.append((t.frames[sel][ok], j, measured[ok]))
        if elevations:
            blocks.append(
                ElevationFactors(
                    np.concatenate([f for f, _, _ in elevations]),
                    np.concatenate([np.full(len(f), j) for f, j, _ in elevations]),
                    np.concatenate([e for _, _, e in elevations]),
                    self.mount_height,
                    self.elevation_sigma,
                    fixed,
                    HUBER_K if robust else None,
                )
            )
        blocks.extend(self._ranges(lo, hi, marks, robust))
        return Problem(graph, blocks, values, lo, marks, heights, self.calibrate)

    def _ranges(self, lo: int, hi: int, marks: list[int], robust: bool) -> list:
        """The range factors of the marks' sightings in frames lo..hi, as one block (none
        without ranges).

        A mark's ranges share most of their error (its size, the lens, the blur of its edges:
        on the simulator's frames they run 1-3 % long, frame after frame), so together they
        count as one: each one's std is widened by the root of the mark's count of ranges."""
        ranges = []
        for j in marks:
            t = self.tracks[j]
            ranged = _floor_ranges(t, t.within(lo, hi) & self.inlier[j])
            if ranged is not None:
                frames, measured, std = ranged
                std = std * math.sqrt(np.isfinite(t.ranges).sum())
                ranges.append((frames, np.full(len(frames), j), measured, std))
        if not ranges:
            return []
        frames, ids, measured, std = (np.concatenate(c) for c in zip(*ranges))
        return [RangeFactors(frames, ids, measured, std, HUBER_K if robust else None)]

    def _solve(self, lo: int, hi: int, *, robust: bool):
        """Build, solve and keep the estimates of frames lo..hi; the problem and its values."""
        problem = self._build(lo, hi, robust)
        try:
            values, iterations = optimize(problem, tolerance=self.tolerance)
        except SolveError as exc:
            raise DegenerateGeometry(
                f"the sightings and the odometry do not determine every pose and mark of "
                f"frames {lo}..{hi} ({exc})"
            ) from None
        self.iterations += iterations
        state = problem.state(values)
        self.poses[lo : hi + 1] = state.poses
        for j in problem.marks:
            self.xy[j] = state.marks[j]
        self.z.update(state.heights)
        if self.calibrate:
            self.calibration = state.calibration.copy()
        return problem, values

    # outliers

    def _residuals(self, j: int) -> tuple[np.ndarray, np.ndarray]:
        """Bearing and elevation residuals (in sigmas; NaN where not measured or not used) of
        every sighting of mark j at the current estimates."""
        t = self.tracks[j]
        poses = self.poses[t.frames]
        rel = self.xy[j] - poses[:, :2]
        bearing = wrap_angle(predict_bearings(poses, self.xy[j]) - t.bearings)
        height = self.known[t.mark].height if t.known else self.z.get(j)
        elevation = np.full(len(t.frames), np.nan)
        if self.mount_height is not None and height is not None:
            rho = np.hypot(rel[:, 0], rel[:, 1])
            elevation = np.arctan2(height - self.mount_height, rho) - t.elevations
        return bearing / self.sigma, elevation / self.elevation_sigma

    def _range_residuals(self, j: int) -> np.ndarray:
        """Range residuals (in sigmas; NaN where not measured) of mark j's sightings."""
        t = self.tracks[j]
        out = np.full(len(t.frames), np.nan)
        ranged = _floor_ranges(t, np.ones(len(t.frames), dtype=bool))
        if ranged is None:
            return out
        frames, measured, std = ranged
        rel = self.xy[j] - self.poses[frames, :2]
        out[np.isfinite(t.ranges)] = (np.hypot(rel[:, 0], rel[:, 1]) - measured) / std
        return out

    def _refuse_outliers(self) -> bool:
        """Mark the sightings beyond the gate as outliers (all others as inliers), refuse the
        new marks with too many of them or too little parallax left; whether anything
        changed."""
        changed = False
        for j, t in enumerate(self.tracks):
            if j not in self.xy:
                continue
            rb, re = self._residuals(j)
            inlier = (np.abs(rb) <= OUTLIER_GATE) & ~(np.abs(re) > OUTLIER_GATE)
            inlier &= ~(np.abs(self._range_residuals(j)) > OUTLIER_GATE)
            if not np.array_equal(inlier, self.inlier[j]):
                changed = True
                self.inlier[j] = inlier
            if t.known:
                continue
            share = 1.0 - inlier.mean()
            spread = self._parallax(j, inlier)
            reason = None
            if share > MAX_OUTLIER_SHARE:
                reason = (
                    LeftOutReason.OUTLYING,
                    f"its rays do not meet: {int((~inlier).sum())} of {len(inlier)} sightings "
                    f"miss its estimate by more than {OUTLIER_GATE:g} sigma",
                )
            elif inlier.sum() < MIN_RAYS or spread < self.min_parallax:
                reason = (
                    LeftOutReason.LOW_PARALLAX_WITHOUT_OUTLIERS,
                    f"parallax {math.degrees(spread):.1f}° under "
                    f"{math.degrees(self.min_parallax):.1f}° without its outliers",
                )
            if reason is not None:
                del self.xy[j]
                self.z.pop(j, None)
                self.reason[j] = reason
                changed = True
        return changed

    def _parallax(self, j: int, mask=None) -> float:
        """The parallax of mark j's rays (those in ``mask``) at the current poses, radians."""
        t = self.tracks[j]
        mask = np.ones(len(t.frames), dtype=bool) if mask is None else mask
        poses = self.poses[t.frames[mask]]
        return parallax(poses[:, 2] + t.bearings[mask])

    # the result

    def _result(self, problem: Problem, values) -> SurveyResult:
        """The result of the last solve: its estimates with the marginals' covariances."""
        try:
            marg = marginals(problem, values)
        except SolveError as exc:
            raise DegenerateGeometry(
                f"the sightings and the odometry do not determine every pose and mark ({exc})"
            ) from None
        estimates = [self._estimate(j, problem, marg) for j in problem.marks]
        outliers = [o for j in problem.marks for o in self._outliers(j)]
        outliers.sort(key=lambda o: o.sighting)
        placed_covariance = _joint_covariance(
            marg, [j for j in problem.marks if not self.tracks[j].known], problem.heights
        )
        return SurveyResult(
            map=self._map(estimates),
            marks=tuple(estimates),
            left_out=tuple(self._left_out()),
            outliers=tuple(outliers),
            stamps=self.stamps,
            poses=self.poses.copy(),
            pose_covariances=self._pose_covariances(marg),
            calibration=self._calibration(marg),
            sigma=self.sigma,
            elevation_sigma=self.elevation_sigma,
            min_parallax=self.min_parallax,
            iterations=self.iterations,
            notes=tuple(self.notes),
            placed_covariance=placed_covariance,
        )

    def _pose_covariances(self, marg) -> np.ndarray:
        """Every pose's covariance in the floor frame, (N, 3, 3) (GTSAM's is in the pose's)."""
        covs = np.empty((self.n, 3, 3))
        for i in range(self.n):
            c, s = math.cos(self.poses[i, 2]), math.sin(self.poses[i, 2])
            rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
            covs[i] = rot @ marg.marginalCovariance(pose_key(i)) @ rot.T
        return covs

    def _outliers(self, j: int) -> list[Outlier]:
        """Mark j's sightings refused as outliers, with their residuals."""
        t = self.tracks[j]
        rb, re = self._residuals(j)
        return [
            Outlier(
                int(t.index[k]),
                int(t.frames[k]),
                t.mark,
                float(rb[k]),
                None if np.isnan(re[k]) else float(re[k]),
            )
            for k in np.flatnonzero(~self.inlier[j])
        ]

    def _estimate(self, j: int, problem: Problem, marg) -> MarkEstimate:
        """Mark j as solved, with its marginal covariance."""
        t = self.tracks[j]
        inlier = self.inlier[j]
        height = self.known[t.mark].height if t.known else self.z.get(j)
        height_std = None
        if j in problem.heights:
            height_std = float(math.sqrt(marg.marginalCovariance(height_key(j))[0, 0]))
        return MarkEstimate(
            t.mark,
            t.target,
            float(self.xy[j][0]),
            float(self.xy[j][1]),
            None if height is None else float(height),
            marg.marginalCovariance(mark_key(j)),
            height_std,
            self._parallax(j, inlier),
            tuple(int(f) for f in t.frames[inlier]),
            tuple(int(f) for f in t.frames[~inlier]),
            t.known,
            None if t.known else viewing_direction(self.xy[j], self.poses[t.frames[inlier], :2]),
        )

    def _left_out(self) -> list[LeftOut]:
        """The new marks not placed, each with its reason."""
        out = []
        for j, t in enumerate(self.tracks):
            if t.known or j in self.xy:
                continue
            code, reason = self.reason.get(j, (LeftOutReason.NOT_PLACED, "not placed"))
            out.append(
                LeftOut(
                    t.mark,
                    t.target,
                    reason,
                    self._parallax(j),
                    tuple(int(f) for f in t.frames),
                    code,
                )
            )
        return out

    def _calibration(self, marg) -> dict | None:
        """The odometry's calibration as estimated, with its std; None when not estimated."""
        if not self.calibrate:
            return None
        c_cov = marg.marginalCovariance(CALIBRATION_KEY)
        return {
            "heading_drift": float(self.calibration[0]),
            "heading_drift_std": float(math.sqrt(c_cov[0, 0])),
            "scale": float(self.calibration[1]),
            "scale_std": float(math.sqrt(c_cov[1, 1])),
        }

    def _map(self, estimates: list[MarkEstimate]) -> MarkMap:
        """The map to write: the known marks unchanged, then every placed mark."""
        placed = [e.mark() for e in estimates if not e.known]
        if self.known_map is None:
            return MarkMap(tuple(placed), "", "")
        return MarkMap(
            tuple(self.known_map.marks) + tuple(placed),
            self.known_map.name,
            self.known_map.description,
        )


def _joint_covariance(marg, marks: list[int], heights) -> np.ndarray:
    """The joint marginal covariance of the marks' (x, y, height), (3 M, 3 M); a mark without
    a height variable has its height's row and column zero."""
    keys, rows = [], []
    for n, j in enumerate(marks):
        keys.append(mark_key(j))
        rows.append((3 * n, 2))
        if j in heights:
            keys.append(height_key(j))
            rows.append((3 * n + 2, 1))
    out = np.zeros((3 * len(marks), 3 * len(marks)))
    if not keys:
        return out
    joint = marg.jointMarginalCovariance(gtsam.KeyVector(keys))
    for a, (ra, na) in zip(keys, rows):
        for b, (rb, nb) in zip(keys, rows):
            out[ra : ra + na, rb : rb + nb] = joint.at(a, b)
    return out


def _floor_ranges(track, mask):
    """The frames, floor distances and their std (metres) of a track's ranges within
    ``mask``; None when none is measured."""
    ok = mask & np.isfinite(track.ranges)
    if not ok.any():
        return None
    return track.frames[ok], track.ranges[ok], track.range_sigmas[ok]


def _pose_prior(prior):
    """GTSAM's prior on frame 0: the Pose's floor-frame covariance turned into its own frame."""
    c, s = math.cos(prior.heading), math.sin(prior.heading)
    rot = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    cov = rot @ np.asarray(prior.covariance, dtype=float) @ rot.T
    return gtsam.PriorFactorPose2(
        pose_key(0),
        gtsam.Pose2(prior.x, prior.y, prior.heading),
        gtsam.noiseModel.Gaussian.Covariance(cov),
    )
