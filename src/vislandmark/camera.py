"""Camera model: image size, focal lengths in pixels, distortion, mounting, bearings (App. A)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

THESIS_WIDTH, THESIS_HEIGHT = 512, 480
THESIS_FOV_DEG = (30.8, 23.3)


@dataclass(frozen=True)
class Camera:
    """A pinhole camera with optional lens distortion, mounted on the vehicle.

    Parameters
    ----------
    width, height : int
        Image size, pixels.
    fx, fy : float
        Focal lengths, pixels (fx = width / 2 / tan(hfov / 2)).
    cx, cy : float
        Principal point, pixels, with the origin at the centre of the top-left pixel.
    distortion : tuple of float, optional
        OpenCV distortion coefficients (k1, k2, p1, p2[, k3]).
    pan : float
        Rotation of the camera on its mount about the vertical axis, radians, counter-clockwise
        (to the left) positive.
    tilt : float
        Rotation about the camera's horizontal axis, radians, upward positive.
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    distortion: tuple[float, ...] | None = None
    pan: float = 0.0
    tilt: float = 0.0

    @classmethod
    def thesis(cls, *, pan: float = 0.0, tilt: float = 0.0) -> Camera:
        """The thesis's camera: 512 x 480 pixels, 30.8° x 23.3° field of view (16 mm lens)."""
        hfov, vfov = (math.radians(a) for a in THESIS_FOV_DEG)
        return cls(
            width=THESIS_WIDTH,
            height=THESIS_HEIGHT,
            fx=THESIS_WIDTH / 2 / math.tan(hfov / 2),
            fy=THESIS_HEIGHT / 2 / math.tan(vfov / 2),
            cx=(THESIS_WIDTH - 1) / 2,
            cy=(THESIS_HEIGHT - 1) / 2,
            pan=pan,
            tilt=tilt,
        )

    @property
    def matrix(self) -> np.ndarray:
        """The 3 x 3 intrinsic matrix K."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def bearing(self, u: float, v: float) -> float:
        """Horizontal angle to the pixel (u, v), radians, vehicle frame, to the left positive.

        Eq. A-1, beta = atan(u / f), with u measured from the principal point, plus the pan.
        """
        return self.pan + math.atan2(-(u - self.cx), self.fx)
