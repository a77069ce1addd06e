"""Odometry fusion: an extended Kalman filter over the pose and a frame's sightings (§7.2), that
can also learn the odometry's heading drift and distance scale.

It keeps the pose through frames that see only one or two marks, the case the thesis leaves to
further work (App. A, last paragraph, and §7.2); the measurement model is that of
:mod:`vislandmark.pose.geometry`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._validate import check_number, check_type
from ..pose.geometry import (
    DEFAULT_GATE,
    DEFAULT_SIGMA,
    Pose,
    check_sigma,
    marks_array,
    predict_ranges,
    predict_sightings,
    range_noise,
    sighting_noise,
    wrap_angle,
)
from .consider import ConsideredErrors, SightingRows
from .motion import MotionNoise, correct, increment_covariance, step, step_jacobians

ITERATIONS = 5
"""Most relinearisations of :meth:`PoseFilter.update_many`'s joint step."""

HALVINGS = 8
"""Most halvings of one relinearised step that does not lower the cost."""

CONVERGED = 1e-3
"""The joint step is relinearised until it moves the pose by less than this many standard
deviations (of the predicted pose)."""

LEARN_STD = 0.15
"""Position standard deviation (root of the trace, metres) under which the sightings teach
the filter the odometry's drift and scale."""


@dataclass(frozen=True)
class Innovation:
    """The record of one bearing of :meth:`PoseFilter.update` or :meth:`~PoseFilter.update_many`.

    Attributes
    ----------
    innovation : float
        Measured minus predicted bearing, radians, wrapped.
    variance : float
        Its predicted variance H P H^T + sigma^2, rad^2.
    mahalanobis2 : float
        innovation^2 / variance.
    accepted : bool
        False when the gate refused it.
    """

    innovation: float
    variance: float
    mahalanobis2: float
    accepted: bool


class PoseFilter:
    """Extended Kalman filter over (x, y, heading), fusing wheel odometry with single bearings.

    Keeps the pose through frames with one or two marks (thesis App. A, last paragraph, and
    §7.2): each bearing to a mapped mark is one scalar update, gated by its Mahalanobis distance.

    Motion model (:meth:`predict`), with the increments (d, dtheta) applied at the mid heading:

        x += d' cos(heading + dtheta' / 2),  y += d' sin(heading + dtheta' / 2),
        heading += dtheta',  dtheta' = dtheta - b |d|,  d' = (1 + c) d

    and the increments' noise variances proportional to the distance and turn:

        var(d) = slip^2 |d|,   var(dtheta) = turn_slip^2 |dtheta| + drift^2 |d|

    so the random errors accumulate as a random walk, independent of how often predict is
    called. ``b`` is the odometry's heading drift, radians per metre driven in either direction
    (a wheel-diameter difference turns the vehicle's idea of its heading steadily one way). With
    ``bias_std`` > 0 it is a fourth state, learnt from the bearings: it starts at ``bias`` with
    that standard deviation and wanders by ``bias_walk`` per square root of a metre. With
    ``bias_std`` = 0 it stays at ``bias`` (0 by default: the plain three-state filter), and the
    parameters must then be generous enough to cover a steady drift between two sightings. A
    filter that is too confident refuses good bearings at the gate and then loses the pose.
    ``c`` is the correction of the odometry's distance scale (-0.03 for odometry that reads 3 %
    long): in the same way a fifth state when ``scale_std`` > 0, else fixed at ``scale``.

    Parameters
    ----------
    initial : Pose
        Starting pose and covariance.
    noise : MotionNoise, keyword only
        The odometry's random walk (``slip``, ``turn_slip``, ``drift``; the default for every
        :meth:`predict` that is given none) and the priors of its drift and scale
        (``bias_std``, ``scale_std``: 0 keeps one fixed) and their walks.
    gate : float
        Mahalanobis gate on the squared normalised innovation (chi-square, 1 degree of freedom;
        9.0 is 3 sigma, 6.63 is 1 %).
    bias : float
        Starting estimate of the odometry's heading drift, rad / m (positive: the odometry
        reports more counter-clockwise turn than there was).
    scale : float
        Starting estimate of the distance correction ``c``, fraction.
    """

    def __init__(
        self,
        initial: Pose,
        *,
        noise: MotionNoise | None = None,
        gate: float = DEFAULT_GATE,
        bias: float = 0.0,
        scale: float = 0.0,
    ) -> None:
        if not isinstance(initial, Pose):
            raise TypeError(f"The parameter `initial` must be a Pose, got {initial!r}")
        self.noise = MotionNoise() if noise is None else check_type(noise, "noise", MotionNoise)
        self.gate = check_number(gate, "gate", low=0.0)
        bias = check_number(bias, "bias")
        scale = check_number(scale, "scale", low=-0.5, high=0.5)
        learnt = np.array([self.noise.bias_std, self.noise.scale_std])
        self._walk = np.square([self.noise.bias_walk, self.noise.scale_walk]) * (learnt > 0)
        self._x = np.concatenate([initial.vector, [bias, scale]])
        self._p = np.zeros((5, 5))
        self._p[:3, :3] = np.array(initial.covariance, dtype=float)
        self._p[3, 3] = self.noise.bias_std**2
        self._p[4, 4] = self.noise.scale_std**2
        self.accepted = 0
        self.refused = 0
        self.last: Innovation | None = None
        self.considered = ConsideredErrors()

    @property
    def pose(self) -> Pose:
        """The current estimate, with its stated covariance (:attr:`stated_covariance`)."""
        return Pose(self._x[0], self._x[1], self._x[2], self.stated_covariance)

    @property
    def stated_covariance(self) -> np.ndarray:
        """The 3 x 3 covariance a claim states: the filter's (:attr:`pose_covariance`) and
        that of the sightings' shared errors (:mod:`~vislandmark.tracking.consider`)."""
        return self._p[:3, :3] + self.considered.covariance

    @property
    def bias(self) -> float:
        """The odometry's heading drift in use, rad / m."""
        return float(self._x[3])

    @property
    def bias_std(self) -> float:
        """Its standard deviation, rad / m (0 when it is not learnt)."""
        return math.sqrt(max(float(self._p[3, 3]), 0.0))

    @property
    def scale(self) -> float:
        """The correction of the odometry's distance scale in use, fraction."""
        return float(self._x[4])

    @property
    def scale_std(self) -> float:
        """Its standard deviation, fraction (0 when it is not learnt)."""
        return math.sqrt(max(float(self._p[4, 4]), 0.0))

    def reset(self, pose: Pose) -> None:
        """Replace the pose and its covariance, keeping the heading drift and scale learnt so
        far (their correlation with the old pose is dropped)."""
        if not isinstance(pose, Pose):
            raise TypeError(f"The parameter `pose` must be a Pose, got {pose!r}")
        self._x[:3] = pose.vector
        self._p[:3, :] = 0.0
        self._p[:, :3] = 0.0
        self._p[:3, :3] = np.array(pose.covariance, dtype=float)
        self.considered.clear()

    def inflate(self, extra) -> None:
        """Add ``extra`` (3 x 3: x, y in metres, heading in radians) to the pose's covariance."""
        extra = np.asarray(extra, dtype=float)
        if extra.shape != (3, 3) or not np.all(np.isfinite(extra)):
            raise ValueError(f"The parameter `extra` must be a finite 3 x 3 array, got {extra!r}")
        self._p[:3, :3] += extra

    def copy(self) -> PoseFilter:
        """An independent filter in the same state (for hypotheses that split)."""
        twin = object.__new__(PoseFilter)
        twin.__dict__.update(self.__dict__)
        twin._x = self._x.copy()
        twin._p = self._p.copy()
        twin._walk = self._walk.copy()
        twin.considered = self.considered.copy()
        return twin

    @property
    def mean(self) -> np.ndarray:
        """(x, y, heading) of the estimate, a copy."""
        return self._x[:3].copy()

    @property
    def pose_covariance(self) -> np.ndarray:
        """The 3 x 3 covariance of (x, y, heading), a copy."""
        return self._p[:3, :3].copy()

    def predict(self, d_forward: float, d_turn: float, noise: MotionNoise | None = None) -> None:
        """Apply one odometry increment: d_forward metres along the heading, d_turn radians CCW.

        The increment is corrected by the learnt scale and drift, d' = (1 + c) d and
        dtheta' = dtheta - b |d| (:func:`~vislandmark.tracking.motion.correct`), applied by
        :func:`~vislandmark.tracking.motion.step`, and its random error
        (:func:`~vislandmark.tracking.motion.increment_covariance`) is that of ``noise``
        (default the filter's :attr:`noise`).
        """
        d = check_number(d_forward, "d_forward")
        dt = check_number(d_turn, "d_turn")
        noise = self.noise if noise is None else noise
        ad = abs(d)
        dd, turn = correct(d, dt, self._x[3], self._x[4])
        f3, g3 = step_jacobians(self._x, dd, turn)
        f = np.eye(5)
        f[:3, :3] = f3
        f[:3, 3] = -ad * g3[:, 1]
        f[:3, 4] = d * g3[:, 0]
        cov = increment_covariance(
            d, dt, noise, heading=self._x[2], bias=self._x[3], scale=self._x[4]
        )
        self._x[:3] = step(self._x[:3], dd, turn)
        self.considered.move(f3, dd, turn)
        self._p = f @ self._p @ f.T
        self._p[:3, :3] += cov
        self._p[3:, 3:] += np.diag(self._walk * ad)

    def update(self, bearing: float, mark_xy, sigma: float = DEFAULT_SIGMA) -> bool:
        """Fuse one bearing to a mark at ``mark_xy`` (metres); False if the gate refused it.

        The innovation nu = wrap(beta - h(x)) with variance S = H P H^T + sigma^2 is accepted
        when nu^2 / S <= gate; the state then takes the Kalman step with the Joseph-form
        covariance update. The record is left in :attr:`last`, the counts in :attr:`accepted`
        and :attr:`refused`.
        """
        bearing = check_number(bearing, "bearing")
        mark = marks_array([mark_xy], "mark_xy", count=1)
        model = Measurements.of([bearing], mark, sigma)
        x0, p0 = self._x.copy(), self._p
        pred, h0, r0 = model.at(x0)
        nu = float(model.residual(pred)[0])
        s = float((h0 @ p0[:3, :3] @ h0.T + r0)[0, 0])
        accepted = nu * nu / s <= self.gate
        if accepted:
            x, gain, h, r = self._joint_step(x0, p0, model, model.all, False)
            self._commit(x, gain, h, r, p0, model.rows(model.all, h, r))
        self.accepted += accepted
        self.refused += not accepted
        self.last = Innovation(nu, s, nu * nu / s, accepted)
        return accepted

    def update_information(self, info, rows: SightingRows | None = None) -> None:
        """One Kalman step from a frame's sightings summed in information form.

        ``info`` holds b = sum H' R^-1 nu and M = sum H' R^-1 H over the sightings,
        linearised at the current pose (3 values, then M's lower triangle: 00, 10, 11, 20,
        21, 22), as :class:`~vislandmark.tracking.jcbb.JointAssociation` carries them. With A the
        pose's columns of P and G = (I + M P_pose)^-1, the gain's product with the
        innovations is A G b and with the Jacobian A G M (push-through identity), so no
        measurement-sized matrix is formed. The drift and scale are learnt or only
        considered as in :meth:`update_many`. ``rows`` (:meth:`sighting_rows`) are the
        sightings summed, whose shared errors are then considered; None considers none.
        """
        b = np.asarray(info[:3], dtype=float)
        m = np.empty((3, 3))
        m[0, 0], m[1, 0], m[1, 1], m[2, 0], m[2, 1], m[2, 2] = info[3:9]
        m[0, 1], m[0, 2], m[1, 2] = m[1, 0], m[2, 0], m[2, 1]
        p = self._p
        a = p[:, :3]
        g = np.linalg.inv(np.eye(3) + m @ p[:3, :3])
        ag = a @ g
        learning = math.sqrt(max(p[0, 0] + p[1, 1], 0.0)) < LEARN_STD
        if learning:
            self._x = self._x + ag @ b
            self._p = p - ag @ m @ a.T
        else:
            agd = ag.copy()
            agd[3:] = 0.0
            kh = np.zeros((5, 5))
            kh[:, :3] = agd @ m
            i_kh = np.eye(5) - kh
            self._x = self._x + agd @ b
            self._p = i_kh @ p @ i_kh.T + agd @ m @ agd.T
        self._p = 0.5 * (self._p + self._p.T)
        self._x[2] = wrap_angle(self._x[2])
        if rows is not None:
            self.considered.update(p[:3, :3], self._p[:3, :3], rows)

    def update_many(
        self,
        bearings,
        marks_xy,
        sigma: float = DEFAULT_SIGMA,
        *,
        elevations=None,
        heights=None,
        camera_height: float | None = None,
        sigma_elevation: float | None = None,
        marks_cov=None,
        height_std=None,
        ranges=None,
        range_sigma=None,
        iterate: bool = True,
    ) -> None:
        """Fuse one frame's sightings together: one iterated Kalman step for all of them.

        Each mark gives its bearing, its measured range where it has one, and, when its
        height, the camera's mount height and the elevation are known, its elevation
        (:func:`~vislandmark.pose.geometry.predict_sightings`); a mark's own position
        covariance and height uncertainty widen its measurement noise. Every mark is used
        (the association has tested the sightings jointly: :mod:`~vislandmark.tracking.jcbb`),
        in one joint step relinearised (Gauss-Newton, at most :data:`ITERATIONS` times) about
        the new estimate, so that a first sighting from a wide covariance lands where the
        sightings agree rather than where the first one pulls.

        Parameters
        ----------
        bearings : array_like, shape (N,)
            Radians.
        marks_xy : array_like, shape (N, 2)
            The marks, metres.
        sigma : float
            Bearing noise, radians.
        elevations : array_like, shape (N,), keyword only
            Radians above the camera's horizontal plane; NaN where not measured.
        heights : array_like, shape (N,), keyword only
            The marks' heights, metres; NaN where unknown.
        camera_height : float, keyword only
            The camera's mount height, metres.
        sigma_elevation : float, keyword only
            Elevation noise, radians; default ``sigma``.
        marks_cov : array_like, shape (N, 2, 2), keyword only
            The marks' position covariances, metres^2.
        height_std : array_like, shape (N,), keyword only
            The marks' height standard deviations, metres.
        ranges, range_sigma : array_like, shape (N,), keyword only
            Measured horizontal ranges to the marks and their noise, metres (NaN where none
            is measured): one more row each (:func:`~vislandmark.pose.geometry.predict_ranges`).
        iterate : bool, keyword only
            Relinearise (the default); False takes one Kalman step.
        """
        sightings = {
            "elevations": elevations,
            "heights": heights,
            "camera_height": camera_height,
            "sigma_elevation": sigma_elevation,
            "marks_cov": marks_cov,
            "height_std": height_std,
            "ranges": ranges,
            "range_sigma": range_sigma,
        }
        model = Measurements.of(bearings, marks_xy, sigma, **sightings)
        x, gain, h, r = self._joint_step(self._x.copy(), self._p, model, model.all, iterate)
        self._commit(x, gain, h, r, self._p, model.rows(model.all, h, r))
        self.accepted += len(model.marks)

    def sighting_rows(self, bearings, marks_xy, sigma: float = DEFAULT_SIGMA, **sightings):
        """The rows :meth:`update_many` would fuse, at the current estimate, for
        :meth:`update_information`'s considered errors: its arguments but ``iterate``."""
        model = Measurements.of(bearings, marks_xy, sigma, **sightings)
        _, h, r = model.at(self._x, model.all)
        return model.rows(model.all, h, r)

    def _commit(self, x, gain, h, r, p0, rows: SightingRows) -> None:
        """Take the state of a joint step, with the Joseph-form covariance, and carry the
        considered errors of its ``rows`` through it."""
        a = np.eye(5) - gain @ h
        self._x = x
        self._x[2] = wrap_angle(self._x[2])
        self._p = a @ p0 @ a.T + gain @ r @ gain.T
        self.considered.update(p0[:3, :3], self._p[:3, :3], rows, gain[:3])

    def _joint_step(self, x0, p0, model, rows, iterate):
        """The iterated joint step from (x0, p0) on the measurement ``rows``: (state, gain,
        Jacobian at the state, measurement covariance).

        While the position is known to worse than :data:`LEARN_STD`, the odometry's drift and
        scale are considered, not estimated (Schmidt): their uncertainty widens the pose's,
        but the sightings do not move them, since an error of the pose would be mistaken
        for one of the odometry's."""
        learning = math.sqrt(max(p0[0, 0] + p0[1, 1], 0.0)) < LEARN_STD
        scale = np.sqrt(np.maximum(np.diag(p0)[:3], 1e-18))
        info = np.linalg.inv(p0[:3, :3])

        def cost(x, pred, r):
            d = x[:3] - x0[:3]
            d[2] = wrap_angle(d[2])
            res = model.residual(pred, rows)
            return float(d @ info @ d + res @ np.linalg.solve(r, res))

        def kalman_gain(h3, r):
            h = np.zeros((len(rows), 5))
            h[:, :3] = h3
            ph = p0 @ h.T
            gain = np.linalg.solve(h @ ph + r, ph.T).T
            if not learning:
                gain[3:] = 0.0
            return gain, h

        x = x0.copy()
        pred, h3, r = model.at(x, rows)
        current = cost(x, pred, r)
        for _ in range(ITERATIONS if iterate else 1):
            gain, _ = kalman_gain(h3, r)
            step_ = x0 + gain @ (model.residual(pred, rows) - h3 @ (x0[:3] - x[:3]))
            if not iterate:
                x = step_
                break
            # Gauss-Newton on the MAP cost, its step halved until the cost falls.
            for _ in range(HALVINGS):
                trial_pred, trial_h, trial_r = model.at(step_, rows)
                trial = cost(step_, trial_pred, trial_r)
                if trial <= current:
                    break
                step_ = x + 0.5 * (step_ - x)
            else:
                break
            done = np.max(np.abs(step_[:3] - x[:3]) / scale) < CONVERGED
            x, pred, h3, r, current = step_, trial_pred, trial_h, trial_r, trial
            if done:
                break
        gain, h = kalman_gain(h3, r)
        return x, gain, h, r


class Measurements:
    """The stacked measurements of :meth:`PoseFilter.update_many`: each mark's bearing row,
    then its elevation row and its range row where it has them (row kinds 0, 1, 2), with
    the sighting model (:mod:`~vislandmark.pose.geometry`) that predicts them.

    A mark's position uncertainty correlates its bearing and elevation rows; its range row is
    taken as independent of them, as the association's information sums it
    (:mod:`~vislandmark.tracking.candidates`).

    Attributes
    ----------
    owner : ndarray of int, shape (M,)
        The mark (index into the arguments) of each row.
    kind : ndarray of int, shape (M,)
        0 bearing (radians), 1 elevation (radians), 2 range (metres).
    all : ndarray of int, shape (M,)
        Every row.
    """

    @classmethod
    def of(
        cls,
        bearings,
        marks_xy,
        sigma,
        *,
        elevations=None,
        heights=None,
        camera_height=None,
        sigma_elevation=None,
        marks_cov=None,
        height_std=None,
        ranges=None,
        range_sigma=None,
    ) -> Measurements:
        """The stacked rows of :meth:`PoseFilter.update_many`'s arguments, checked."""
        sigma = check_sigma(sigma)
        se = sigma if sigma_elevation is None else check_sigma(sigma_elevation)
        z_b = np.atleast_1d(np.asarray(bearings, dtype=float))
        if z_b.ndim != 1 or not np.all(np.isfinite(z_b)):
            raise ValueError(f"The parameter `bearings` must be finite numbers, got {bearings!r}")
        n = len(z_b)
        marks = marks_array(marks_xy, "marks_xy", count=n)
        z_e = _column(elevations, n, "elevations")
        heights = _column(heights, n, "heights")
        z_r = _column(ranges, n, "ranges")
        s_r = _column(range_sigma, n, "range_sigma")
        use_r = np.isfinite(z_r)
        if np.any(use_r & ~((z_r > 0) & np.isfinite(s_r) & (s_r > 0))):
            raise ValueError(
                "The parameters `ranges` and `range_sigma` must be positive metres where a "
                f"range is given (NaN: none), got {ranges!r} and {range_sigma!r}"
            )
        cov_m = np.zeros((n, 2, 2)) if marks_cov is None else np.asarray(marks_cov, float)
        std_z = np.zeros(n) if height_std is None else np.asarray(height_std, float)
        use_e = np.isfinite(z_e) & np.isfinite(heights) & (camera_height is not None)
        rows = cls(marks, heights, camera_height, (sigma, se, np.where(use_r, s_r, 1.0)))
        rows._stack((z_b, z_e, z_r), use_e, use_r, cov_m, std_z)
        return rows

    def __init__(self, marks, heights, camera_height, noise) -> None:
        self.marks, self.heights, self.camera_height = marks, heights, camera_height
        self.sigma, self.se, self.s_r = noise

    def _stack(self, measured, use_e, use_r, cov_m, std_z) -> None:
        z_b, z_e, z_r = measured
        self.use_e, self.cov_m, self.std_z = use_e, cov_m, std_z
        dims = 1 + use_e.astype(int) + use_r.astype(int)
        first = np.concatenate([[0], np.cumsum(dims)[:-1]]).astype(int)
        self.owner = np.repeat(np.arange(len(z_b)), dims)
        self.kind = np.zeros(len(self.owner), dtype=int)
        self.kind[first[use_e] + 1] = 1
        self.kind[first[use_r] + 1 + use_e[use_r]] = 2
        self.z = np.empty(len(self.owner))
        self.z[self.kind == 0] = z_b
        self.z[self.kind == 1] = z_e[use_e]
        self.z[self.kind == 2] = z_r[use_r]
        self.all = np.arange(len(self.owner))
        self._z = np.where(use_e, self.heights, np.nan)
        self._any_e = bool(use_e.any())
        self._any_r = bool(use_r.any())
        self._has_cov = bool(np.any(cov_m))

    def at(self, x, rows=None):
        """(prediction, Jacobian (m, 3), covariance (m, m)) of ``rows`` (all) at state x."""
        rows = self.all if rows is None else rows
        b, e, hb, he, dz, rho = predict_sightings(
            x[:3], self.marks, self._z, self.camera_height if self._any_e else None
        )
        cov = self.cov_m if self._has_cov else None
        r_bb, r_ee, _ = sighting_noise(hb, he, dz, self.sigma, self.se, cov, self.std_z)
        hr = np.zeros(hb.shape)
        r_rr = np.ones(len(rho))
        if self._any_r:
            rho, hr = predict_ranges(x[:3], self.marks)
            r_rr = range_noise(hr, self.s_r, cov)
        owners, kind = self.owner[rows], self.kind[rows]
        pred = np.stack([b, np.nan_to_num(e), rho])[kind, owners]
        h = np.stack([hb, he, hr])[kind, owners]
        r = np.diag(np.stack([r_bb, r_ee, r_rr])[kind, owners])
        if self._has_cov:
            jm = -h[:, :2]
            same = (owners[:, None] == owners[None, :]) & ~np.eye(len(rows), dtype=bool)
            same &= (kind[:, None] != 2) & (kind[None, :] != 2)
            cross = np.einsum("ia,iab,jb->ij", jm, self.cov_m[owners], jm)
            r = r + np.where(same, cross, 0.0)
        return pred, h, r

    def rows(self, rows, h, r) -> SightingRows:
        """The considered-error rows of ``rows``, with their Jacobian ``h`` ((m, 3) or
        (m, 5)) and covariance ``r`` (m, m)."""
        owners = self.owner[rows]
        return SightingRows(self.marks[owners], self.kind[rows], np.asarray(h)[:, :3], np.diag(r))

    def sigmas(self, rows=None) -> np.ndarray:
        """Each row's own noise (without the mark's uncertainty): radians, or metres for a
        range."""
        rows = self.all if rows is None else rows
        return np.stack(
            [
                np.full(len(self.marks), self.sigma),
                np.full(len(self.marks), self.se),
                self.s_r,
            ]
        )[self.kind[rows], self.owner[rows]]

    def residual(self, pred, rows=None) -> np.ndarray:
        """Measured less predicted ``pred`` of ``rows`` (all); bearings wrapped."""
        rows = self.all if rows is None else rows
        res = self.z[rows] - pred
        bearing = self.kind[rows] == 0
        res[bearing] = wrap_angle(res[bearing])
        return res


def _column(values, n: int, name: str) -> np.ndarray:
    """An optional per-mark column as a float array of ``n`` (NaN when absent)."""
    if values is None:
        return np.full(n, np.nan)
    out = np.asarray(values, dtype=float).reshape(-1)
    if len(out) != n:
        raise ValueError(f"The parameter `{name}` must hold {n} values, got {len(out)}")
    return out
