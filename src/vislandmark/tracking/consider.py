"""The sightings' shared errors, considered in the stated covariance (Schmidt's consider analysis).

A Kalman filter takes every frame's bearing as new, independent noise, so its covariance shrinks
as one over the frames that see a mark. Much of a real bearing's error is not new in the next
frame: the mark's mapped place is off by the same centimetres, the calibration bends the same
image column the same way, and the mount's pan stays where it is. Such an error moves the
estimate as a bias does, and no number of frames from one place averages it away. On real
bearings (the MRCLAM excerpt in the tests) a robot that barely moves is 15 cm off while its filter
says 2-3 cm.

The filter's estimate is left as it is; what is considered is its error. For each mark and kind
of row (bearing, elevation, range) a vector D, the pose error per unit of that mark's shared
error, is carried through every step: an update with gain K and Jacobian H maps it to
(I - K H) D, plus the update's own column of K for a mark seen in it; a motion step maps it by
the step's Jacobian and renews the error by the share
``exp(-travel / RENEWAL[0] - turn / RENEWAL[1])`` kept (the mark is seen from another place,
through another part of the lens). The considered covariance
is then the sum of ``var D D'`` over the marks, with ``var`` the sighting's whole noise variance
(its bearing noise and the mark's own position uncertainty): the filter's stated noise is taken
as possibly shared, the cautious reading of a noise that stands for calibration and mount errors
as much as for pixel jitter (:data:`~vislandmark.pose.geometry.DEFAULT_SIGMA`). A pose's stated
covariance is the filter's plus this one (:attr:`~vislandmark.tracking.filter.PoseFilter.pose`).

One error is shared by every bearing of a frame, and by every frame: the camera's pan on its
mount. It is considered in the same way, once for all the marks, with the smallest bearing noise
of an update as its variance, and is never renewed: no drive tells a turned camera from a
turned vehicle, so the heading is never stated better than the pan is known.

For frames from one place the considered covariance tends to that of one frame's fix; as the
vehicle drives the marks' errors are renewed, and the filter's own covariance takes over.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

RENEWAL = (2.0, math.pi)
"""Travel (metres) and turn (radians) over which a mark's shared error is renewed by the share
1 - 1/e. Two metres change the direction a mark a few metres off is seen from by tens of
degrees; a turn on the spot renews little (the mark's mapped place is off by the same
centimetres whatever the heading; only the lens's share moves with the mark across the
image), so it takes half a turn."""

NEGLIGIBLE = 1e-10
"""A mark's considered variance (m^2) under which it is forgotten."""


class SightingRows(NamedTuple):
    """The rows of one update, for its considered errors."""

    marks_xy: np.ndarray
    """(K, 2): each row's mark, metres."""
    kinds: np.ndarray
    """(K,): 0 a bearing row, 1 an elevation row, 2 a range row."""
    h: np.ndarray
    """(K, 3): each row's Jacobian by (x, y, heading)."""
    r: np.ndarray
    """(K,): each row's noise variance, radians^2 (metres^2 for a range)."""


class ConsideredErrors:
    """The pose error's response to each sighted mark's shared error, and their variances.

    Keys are (x, y, kind) of a mark (metres, rounded to 0.1 mm; kind 0 bearing, 1 elevation,
    2 range).
    """

    def __init__(self) -> None:
        self._keys: dict[tuple, int] = {}
        self._d = np.zeros((0, 3))
        self._var = np.zeros(0)
        self._pan = np.zeros(3)
        self._pan_var = 0.0

    def __len__(self) -> int:
        return len(self._var)

    def copy(self) -> ConsideredErrors:
        """An independent copy (for hypotheses that split)."""
        twin = ConsideredErrors()
        twin._keys = dict(self._keys)
        twin._d = self._d.copy()
        twin._var = self._var.copy()
        twin._pan = self._pan.copy()
        twin._pan_var = self._pan_var
        return twin

    def clear(self) -> None:
        """Forget every mark (a pose replaced from outside)."""
        self.__init__()

    @property
    def covariance(self) -> np.ndarray:
        """The considered 3 x 3 covariance of (x, y, heading): metres^2, radians^2."""
        marks = (self._d * self._var[:, None]).T @ self._d
        return marks + self._pan_var * np.outer(self._pan, self._pan)

    def move(self, jacobian, d_forward: float, d_turn: float) -> None:
        """Carry the responses through a motion step of Jacobian ``jacobian`` (3 x 3, the pose
        block), renewing the errors by the travel ``d_forward`` (m) and turn ``d_turn`` (rad)."""
        jacobian = np.asarray(jacobian, dtype=float)
        self._pan = jacobian @ self._pan
        if not len(self):
            return
        kept = math.exp(-abs(d_forward) / RENEWAL[0] - abs(d_turn) / RENEWAL[1])
        self._d = (self._d @ jacobian.T) * kept
        if kept < 1.0:
            self._forget()

    def update(self, p_before, p_after, rows: SightingRows, gain=None) -> None:
        """Carry the responses through one update of ``rows`` from pose covariance
        ``p_before`` to ``p_after`` (3 x 3), with the update's ``gain`` (3, K) when it is at
        hand.

        Without the gain, the optimal one's I - K H = P+ P-^-1 and K = P+ H' R^-1 (R taken
        diagonal: exact but for the correlation a mark's own position uncertainty gives its
        rows)."""
        p_after = np.asarray(p_after, dtype=float)
        h = np.asarray(rows.h, dtype=float)
        r = np.asarray(rows.r, dtype=float)
        if gain is not None:
            gain = np.asarray(gain, dtype=float)
            carry, gains = np.eye(3) - gain @ h, gain.T
        else:
            try:
                carry = p_after @ np.linalg.inv(p_before)
            except np.linalg.LinAlgError:
                return
            gains = (p_after @ (h / r[:, None]).T).T
        self._d = self._d @ carry.T
        bearing = np.asarray(rows.kinds) == 0
        self._pan = carry @ self._pan + gains[bearing].sum(axis=0)
        if bearing.any():
            self._pan_var = max(self._pan_var, float(r[bearing].min()))
        xy = np.round(np.asarray(rows.marks_xy, dtype=float), 4)
        for (x, y), kind, gain, var in zip(xy, rows.kinds, gains, r):
            key = (float(x), float(y), int(kind))
            at = self._keys.get(key)
            if at is None:
                self._keys[key] = len(self._var)
                self._d = np.vstack([self._d, gain])
                self._var = np.append(self._var, var)
            else:
                self._d[at] += gain
                self._var[at] = var
        self._forget()

    def _forget(self) -> None:
        """Drop the marks whose considered variance is negligible."""
        size = self._var * np.einsum("ij,ij->i", self._d, self._d)
        keep = size >= NEGLIGIBLE
        if keep.all():
            return
        order = sorted(self._keys, key=self._keys.get)
        self._keys = {k: i for i, k in enumerate(k for k, s in zip(order, keep) if s)}
        self._d = self._d[keep]
        self._var = self._var[keep]
