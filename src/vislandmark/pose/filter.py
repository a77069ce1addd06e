"""Odometry fusion: an extended Kalman filter over the pose, one bearing at a time (§7.2), that
can also learn the odometry's heading drift and distance scale.

It keeps the pose through frames that see only one or two marks, the case the thesis leaves to
further work (App. A, last paragraph, and §7.2); the measurement model is that of
:mod:`vislandmark.pose.geometry`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._validate import check_number
from .geometry import (
    DEFAULT_GATE,
    DEFAULT_SIGMA,
    Pose,
    _check_sigma,
    _jacobian,
    _marks_array,
    wrap_angle,
)

ITERATIONS = 5
"""Most relinearisations of :meth:`PoseFilter.update_many`'s joint step."""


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
    slip : float
        Forward distance error after 1 m of travel, m / sqrt(m) (0.02: 2 cm after 1 m).
    turn_slip : float
        Turn error after turning 1 rad, rad / sqrt(rad).
    drift : float
        Random heading error after 1 m of travel, rad / sqrt(m).
    gate : float
        Mahalanobis gate on the squared normalised innovation (chi-square, 1 degree of freedom;
        9.0 is 3 sigma, 6.63 is 1 %).
    bias : float
        Starting estimate of the odometry's heading drift, rad / m (positive: the odometry
        reports more counter-clockwise turn than there was).
    bias_std : float
        Its starting standard deviation, rad / m; 0 keeps it fixed.
    bias_walk : float
        How far the drift may wander, rad / m per sqrt(m) driven (used when ``bias_std`` > 0).
    scale : float
        Starting estimate of the distance correction ``c``, fraction.
    scale_std : float
        Its starting standard deviation, fraction; 0 keeps it fixed.
    scale_walk : float
        How far it may wander, fraction per sqrt(m) driven (used when ``scale_std`` > 0).
    """

    def __init__(
        self,
        initial: Pose,
        *,
        slip: float = 0.02,
        turn_slip: float = 0.02,
        drift: float = 0.01,
        gate: float = DEFAULT_GATE,
        bias: float = 0.0,
        bias_std: float = 0.0,
        bias_walk: float = 0.0,
        scale: float = 0.0,
        scale_std: float = 0.0,
        scale_walk: float = 0.0,
    ) -> None:
        if not isinstance(initial, Pose):
            raise TypeError(f"The parameter `initial` must be a Pose, got {initial!r}")
        self.slip = check_number(slip, "slip", low=0.0)
        self.turn_slip = check_number(turn_slip, "turn_slip", low=0.0)
        self.drift = check_number(drift, "drift", low=0.0)
        self.gate = check_number(gate, "gate", low=0.0)
        bias = check_number(bias, "bias")
        bias_std = check_number(bias_std, "bias_std", low=0.0)
        self.bias_walk = check_number(bias_walk, "bias_walk", low=0.0)
        scale = check_number(scale, "scale", low=-0.5, high=0.5)
        scale_std = check_number(scale_std, "scale_std", low=0.0)
        self.scale_walk = check_number(scale_walk, "scale_walk", low=0.0)
        self._walk = np.array([self.bias_walk**2 * (bias_std > 0), 0.0])
        self._walk[1] = self.scale_walk**2 * (scale_std > 0)
        self._x = np.concatenate([initial.vector, [bias, scale]])
        self._p = np.zeros((5, 5))
        self._p[:3, :3] = np.array(initial.covariance, dtype=float)
        self._p[3, 3] = bias_std**2
        self._p[4, 4] = scale_std**2
        self.accepted = 0
        self.refused = 0
        self.last: Innovation | None = None

    @property
    def pose(self) -> Pose:
        """The current estimate."""
        return Pose(self._x[0], self._x[1], self._x[2], self._p[:3, :3].copy())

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

    def inflate(self, extra) -> None:
        """Add ``extra`` (3 x 3: x, y in metres, heading in radians) to the pose's covariance."""
        extra = np.asarray(extra, dtype=float)
        if extra.shape != (3, 3) or not np.all(np.isfinite(extra)):
            raise ValueError(f"The parameter `extra` must be a finite 3 x 3 array, got {extra!r}")
        self._p[:3, :3] += extra

    def predict(self, d_forward: float, d_turn: float) -> None:
        """Apply one odometry increment: d_forward metres along the heading, d_turn radians CCW."""
        d = check_number(d_forward, "d_forward")
        dt = check_number(d_turn, "d_turn")
        ad = abs(d)
        k = 1.0 + self._x[4]
        dd = k * d
        turn = dt - self._x[3] * ad
        mid = self._x[2] + turn / 2
        c, s = math.cos(mid), math.sin(mid)
        f = np.eye(5)
        f[0, 2:] = [-dd * s, dd * s * ad / 2, d * c]
        f[1, 2:] = [dd * c, -dd * c * ad / 2, d * s]
        f[2, 3] = -ad
        g = np.array([[k * c, -dd * s / 2], [k * s, dd * c / 2], [0.0, 1.0], [0, 0], [0, 0]])
        q = np.diag([self.slip**2 * ad, self.turn_slip**2 * abs(dt) + self.drift**2 * ad])
        self._x = self._x + np.array([dd * c, dd * s, turn, 0.0, 0.0])
        self._x[2] = wrap_angle(self._x[2])
        self._p = f @ self._p @ f.T + g @ q @ g.T
        self._p[3:, 3:] += np.diag(self._walk * ad)

    def update(self, bearing: float, mark_xy, sigma: float = DEFAULT_SIGMA) -> bool:
        """Fuse one bearing to a mark at ``mark_xy`` (metres); False if the gate refused it.

        The innovation nu = wrap(beta - h(x)) with variance S = H P H^T + sigma^2 is accepted
        when nu^2 / S <= gate; the state then takes the Kalman step with the Joseph-form
        covariance update. The record is left in :attr:`last`, the counts in :attr:`accepted`
        and :attr:`refused`.
        """
        bearing = check_number(bearing, "bearing")
        sigma = _check_sigma(sigma)
        mark = _marks_array([mark_xy], "mark_xy", count=1)
        jac, predicted = _jacobian(self._x[:3], mark)
        h = np.concatenate([jac[0], [0.0, 0.0]])
        nu = float(wrap_angle(bearing - predicted[0]))
        var = float(h @ self._p @ h + sigma**2)
        m2 = nu * nu / var
        ok = m2 <= self.gate
        self.last = Innovation(nu, var, m2, ok)
        if not ok:
            self.refused += 1
            return False
        k = self._p @ h / var
        self._x = self._x + k * nu
        self._x[2] = wrap_angle(self._x[2])
        a = np.eye(5) - np.outer(k, h)
        self._p = a @ self._p @ a.T + sigma**2 * np.outer(k, k)
        self.accepted += 1
        return True

    def update_many(self, bearings, marks_xy, sigma: float = DEFAULT_SIGMA) -> list[Innovation]:
        """Fuse one frame's bearings together: one iterated Kalman step for all of them.

        Each bearing is first gated alone against the predicted pose, as in :meth:`update`;
        the accepted ones then take one joint step, relinearised (Gauss-Newton, at most
        :data:`ITERATIONS` times) about the new estimate, so that a first sighting from a
        wide covariance lands where the bearings agree rather than where the first one
        pulls. A bearing whose residual after the step is beyond the gate (in units of
        ``sigma``) is refused and the step is taken again without it.

        Parameters
        ----------
        bearings : array_like, shape (N,)
            Radians.
        marks_xy : array_like, shape (N, 2)
            The marks, metres.
        sigma : float
            Bearing noise, radians.

        Returns
        -------
        list of Innovation
            One per bearing, against the predicted pose; :attr:`last` is the last one.
        """
        sigma = _check_sigma(sigma)
        z = np.atleast_1d(np.asarray(bearings, dtype=float))
        if z.ndim != 1 or not np.all(np.isfinite(z)):
            raise ValueError(f"The parameter `bearings` must be finite numbers, got {bearings!r}")
        marks = _marks_array(marks_xy, "marks_xy", count=len(z))
        x0, p0 = self._x.copy(), self._p
        h0, predicted = self._jacobian(x0, marks)
        nu = wrap_angle(z - predicted)
        var = np.einsum("ij,jk,ik->i", h0, p0, h0) + sigma**2
        m2 = nu * nu / var
        ok = m2 <= self.gate
        while ok.any():
            x, gain, h = self._joint_step(x0, p0, z[ok], marks[ok], sigma)
            residual = np.abs(wrap_angle(z[ok] - self._jacobian(x, marks[ok])[1])) / sigma
            worst = int(np.argmax(residual))
            if residual[worst] ** 2 <= self.gate:
                a = np.eye(5) - gain @ h
                self._x = x
                self._x[2] = wrap_angle(self._x[2])
                self._p = a @ p0 @ a.T + sigma**2 * gain @ gain.T
                break
            ok[np.flatnonzero(ok)[worst]] = False
        out = [
            Innovation(float(n), float(v), float(m), bool(k)) for n, v, m, k in zip(nu, var, m2, ok)
        ]
        self.accepted += int(ok.sum())
        self.refused += int(len(ok) - ok.sum())
        self.last = out[-1] if out else self.last
        return out

    @staticmethod
    def _jacobian(x, marks):
        jac, predicted = _jacobian(x[:3], marks)
        return np.hstack([jac, np.zeros((len(marks), 2))]), predicted

    def _joint_step(self, x0, p0, z, marks, sigma):
        """The iterated joint step from (x0, p0): (state, gain, Jacobian at the state)."""
        x = x0.copy()
        r = sigma**2 * np.eye(len(z))
        for _ in range(ITERATIONS):
            h, predicted = self._jacobian(x, marks)
            gain = p0 @ h.T @ np.linalg.inv(h @ p0 @ h.T + r)
            step = x0 + gain @ (wrap_angle(z - predicted) - h @ (x0 - x))
            done = np.max(np.abs(step[:3] - x[:3])) < 1e-9
            x = step
            if done:
                break
        return x, gain, h
