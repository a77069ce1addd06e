"""Camera model: image size, focal lengths in pixels, distortion, mounting, bearings (App. A).

Frames
------
Image
    u to the right, v down, pixels, origin at the centre of the top-left pixel.
Camera
    x right, y down, z forward along the optical axis (the OpenCV convention), metres.
Vehicle
    x forward, y left, z up, metres (ROS REP 103). The camera's optical centre is on the vehicle's
    z axis at ``height`` above the floor. The camera is first tilted about its horizontal axis
    (``tilt``, upward positive) and then panned about the vertical axis (``pan``, counter-clockwise
    seen from above, i.e. to the left, positive).

A bearing is the horizontal angle of the ray through a pixel in the vehicle frame, radians,
counter-clockwise (to the left) positive, zero straight ahead. It generalises eq. A-1,
beta = atan(u / f), to lens distortion, tilt and pan.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
import yaml

from .._validate import check_int, check_number
from .._yamlfile import read_yaml_mapping

THESIS_WIDTH, THESIS_HEIGHT = 512, 480
THESIS_FOV_DEG = (30.8, 23.3)
MAX_SIDE = 100_000
"""Largest image width or height accepted, pixels."""

DISTORTION_LENGTHS = (4, 5, 8, 12, 14)
"""Numbers of distortion coefficients OpenCV accepts: (k1, k2, p1, p2[, k3[, k4, k5, k6...]])."""

MAX_TILT = math.radians(89.0)
"""Largest tilt accepted, radians: a camera looking straight up or down has no bearing."""

_UNDISTORT_CRITERIA = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100, 1e-12)

_FILE_KEYS = (
    "name",
    "description",
    "width",
    "height",
    "fx",
    "fy",
    "cx",
    "cy",
    "distortion",
    "pan",
    "tilt",
    "rms",
    "mount_height",
)


@dataclass(frozen=True)
class Camera:
    """A pinhole camera with optional lens distortion, mounted on the vehicle.

    Parameters
    ----------
    width, height : int
        Image size, pixels, positive.
    fx, fy : float
        Focal lengths, pixels, positive (fx = width / 2 / tan(hfov / 2)). They differ when the
        pixels are not square, as on the thesis's camera and frame grabber.
    cx, cy : float
        Principal point, pixels, with the origin at the centre of the top-left pixel.
    distortion : sequence of float, optional
        OpenCV distortion coefficients (k1, k2, p1, p2[, k3[, ...]]): 4, 5, 8, 12 or 14 of them.
        None (or all zeros) for an ideal pinhole.
    pan : float
        Rotation of the camera on its mount about the vertical axis, radians, counter-clockwise
        (to the left) positive.
    tilt : float
        Rotation about the camera's horizontal axis, radians, upward positive, within +-89°.
    name, description : str, keyword only
        Free text from an intrinsics file.
    rms : float or None, keyword only
        The calibration's reprojection error, pixels, when known.
    mount_height : float or None, keyword only
        Height of the optical centre above the floor, metres, when known. With it and a mapped
        mark's ``height``, a detection's row gives the mark's elevation angle, a second
        measurement beside the bearing (see :meth:`elevations`).

    Raises
    ------
    TypeError, ValueError
        An argument of the wrong type, a non-positive size or focal length, a non-finite number.

    Examples
    --------
    >>> cam = Camera(512, 480, 900.0, 1100.0, 255.5, 239.5)
    >>> round(math.degrees(cam.bearing(155.5, 239.5)), 4)
    6.3402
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
    name: str = field(default="", kw_only=True)
    description: str = field(default="", kw_only=True)
    rms: float | None = field(default=None, kw_only=True)
    mount_height: float | None = field(default=None, kw_only=True)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "width", check_int(self.width, "width", low=1, high=MAX_SIDE))
        set_(self, "height", check_int(self.height, "height", low=1, high=MAX_SIDE))
        for key in ("fx", "fy"):
            value = check_number(getattr(self, key), key)
            if value <= 0:
                raise ValueError(f"The parameter `{key}` must be positive (pixels), got {value}")
            set_(self, key, value)
        set_(self, "cx", check_number(self.cx, "cx"))
        set_(self, "cy", check_number(self.cy, "cy"))
        set_(self, "pan", check_number(self.pan, "pan"))
        set_(self, "tilt", check_number(self.tilt, "tilt", low=-MAX_TILT, high=MAX_TILT))
        set_(self, "distortion", _check_distortion(self.distortion))
        if not isinstance(self.name, str):
            raise TypeError(f"The parameter `name` must be a string, got {self.name!r}")
        if not isinstance(self.description, str):
            raise TypeError(
                f"The parameter `description` must be a string, got {self.description!r}"
            )
        if self.rms is not None:
            set_(self, "rms", check_number(self.rms, "rms", low=0.0))
        if self.mount_height is not None:
            set_(self, "mount_height", check_number(self.mount_height, "mount_height", low=0.0))

    @classmethod
    def thesis(cls, *, pan: float = 0.0, tilt: float = 0.0) -> Camera:
        """The thesis's camera: 512 x 480 pixels, 30.8° x 23.3° field of view (16 mm lens).

        Pulnix TM-450 with a Matrox grabber (Table 4.1, Appendix C). The focal lengths follow from
        the field of view, fx = 256 / tan(15.4°) = 929.4 px and fy = 240 / tan(11.65°) = 1164.0 px:
        the digitised pixels are not square.
        """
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
            name="thesis",
            description="Pulnix TM-450, 16 mm lens, Matrox grabber (thesis Table 4.1)",
        )

    @classmethod
    def load(cls, path: str | Path) -> Camera:
        """Read a camera file (see ``docs/formats.md``, *The camera file*).

        Keys: ``width``, ``height`` (pixels, integers), ``fx``, ``fy``, ``cx``, ``cy`` (pixels),
        ``distortion`` (a list of 4, 5, 8, 12 or 14 OpenCV coefficients, or empty / null);
        optional ``pan``, ``tilt`` (degrees), ``rms`` (pixels), ``mount_height`` (metres),
        ``name``, ``description``.

        Raises
        ------
        ValueError
            The file cannot be read, or a key is missing, unknown or of the wrong type or range;
            the message names the file, the key and what was expected.
        """
        data = read_yaml_mapping(path)
        unknown = sorted(str(k) for k in data if k not in _FILE_KEYS)
        if unknown:
            raise ValueError(
                f"{path}: unknown key `{unknown[0]}` (allowed: {', '.join(_FILE_KEYS)})"
            )
        for key in ("width", "height", "fx", "fy", "cx", "cy", "distortion"):
            if key not in data:
                raise ValueError(f"{path}: missing key `{key}`")
        kwargs: dict = {}
        for key in ("width", "height"):
            kwargs[key] = _file_int(path, data, key)
        for key in ("fx", "fy"):
            kwargs[key] = _file_number(path, data, key, positive=True)
        for key in ("cx", "cy"):
            kwargs[key] = _file_number(path, data, key)
        kwargs["distortion"] = _file_distortion(path, data.get("distortion"))
        if data.get("pan") is not None:
            kwargs["pan"] = math.radians(_file_number(path, data, "pan"))
        if data.get("tilt") is not None:
            tilt = _file_number(path, data, "tilt")
            if abs(math.radians(tilt)) > MAX_TILT:
                raise ValueError(
                    f"{path}: key `tilt` must be within +-{math.degrees(MAX_TILT):.0f} degrees, "
                    f"got {tilt}"
                )
            kwargs["tilt"] = math.radians(tilt)
        if data.get("rms") is not None:
            kwargs["rms"] = _file_number(path, data, "rms", nonnegative=True)
        if data.get("mount_height") is not None:
            kwargs["mount_height"] = _file_number(path, data, "mount_height", nonnegative=True)
        for key in ("name", "description"):
            value = data.get(key)
            if value is None:
                continue
            if not isinstance(value, str):
                raise ValueError(f"{path}: key `{key}` must be a string, got {value!r}")
            kwargs[key] = value
        return cls(**kwargs)

    def save(self, path: str | Path) -> None:
        """Write the camera file that :meth:`load` reads back.

        See ``docs/formats.md``, *The camera file*. Pan and tilt are written in degrees (so they
        come back to within a rounding of the conversion, ~1e-16 rad); every other number exactly
        as stored.

        Raises
        ------
        ValueError
            The file cannot be written; the message names it and says why.
        """
        data: dict = {}
        if self.name:
            data["name"] = self.name
        if self.description:
            data["description"] = self.description
        data.update(
            width=self.width,
            height=self.height,
            fx=self.fx,
            fy=self.fy,
            cx=self.cx,
            cy=self.cy,
            distortion=list(self.distortion) if self.distortion else [],
            pan=math.degrees(self.pan),
            tilt=math.degrees(self.tilt),
        )
        if self.rms is not None:
            data["rms"] = self.rms
        if self.mount_height is not None:
            data["mount_height"] = self.mount_height
        try:
            Path(path).write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
        except OSError as exc:
            raise ValueError(f"{path}: cannot be written ({exc.strerror or exc})") from None

    def scaled(self, width: int, height: int) -> Camera:
        """The same camera at another resolution of its whole sensor (the same aspect ratio).

        Focal lengths and the principal point are scaled by ``width / self.width`` (pixel
        centres: ``c' = (c + 0.5) s - 0.5``); distortion, pan and tilt are kept.

        Raises
        ------
        ValueError
            ``width / height`` is not exactly ``self.width / self.height`` (a crop or another
            sensor mode, which no scaling gives).
        """
        width = check_int(width, "width", low=1, high=MAX_SIDE)
        height = check_int(height, "height", low=1, high=MAX_SIDE)
        if width * self.height != height * self.width:
            raise ValueError(
                f"a {self.width}x{self.height} calibration cannot be scaled to {width}x{height}: "
                "the aspect ratios differ"
            )
        s = width / self.width
        return Camera(
            width,
            height,
            self.fx * s,
            self.fy * s,
            (self.cx + 0.5) * s - 0.5,
            (self.cy + 0.5) * s - 0.5,
            self.distortion,
            self.pan,
            self.tilt,
            name=self.name,
            description=self.description,
            rms=None if self.rms is None else self.rms * s,
            mount_height=self.mount_height,
        )

    def for_frame(self, width: int, height: int, *, source: str = "the camera") -> Camera:
        """This camera for frames of ``width`` x ``height`` pixels: itself, or scaled.

        Parameters
        ----------
        width, height : int
            The frames' size, pixels.
        source : str, keyword only
            What the error calls the calibration (the camera file's name).

        Returns
        -------
        Camera
            ``self`` when the sizes are equal; :meth:`scaled` when only the resolution differs
            (the same aspect ratio exactly). Callers compare ``result is self`` to say so.

        Raises
        ------
        ValueError
            Another aspect ratio: the calibration does not hold for these frames (see
            ``docs/formats.md``, *The camera file*).
        """
        if (width, height) == (self.width, self.height):
            return self
        if width * self.height != height * self.width:
            raise ValueError(
                f"{source} is calibrated for {self.width}x{self.height} pixels but the frames "
                f"are {width}x{height} (another aspect ratio): calibrate the camera at the "
                "frames' size"
            )
        return self.scaled(width, height)

    @property
    def matrix(self) -> np.ndarray:
        """The 3 x 3 intrinsic matrix K."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def fov(self) -> tuple[float, float]:
        """Horizontal and vertical field of view of the ideal pinhole, radians."""
        return (
            2 * math.atan(self.width / 2 / self.fx),
            2 * math.atan(self.height / 2 / self.fy),
        )

    def bearing(self, u: float, v: float) -> float:
        """Horizontal angle to the pixel (u, v), radians, vehicle frame, to the left positive.

        See :meth:`bearings`; this is its scalar form.
        """
        u = check_number(u, "u")
        v = check_number(v, "v")
        return float(self.bearings(np.array([u]), np.array([v]))[0])

    def bearings(self, u, v) -> np.ndarray:
        """Horizontal angles to pixels, radians, vehicle frame, counter-clockwise positive.

        Eq. A-1 generalised: the pixels are undistorted (``cv2.undistortPoints``, iterated to
        convergence) to normalised coordinates (x_n, y_n), the ray (x_n, y_n, 1) in camera
        coordinates is rotated by the tilt into the vehicle frame, and its horizontal angle plus
        the pan is the bearing:

            beta = atan2(-x_n, cos(tilt) + y_n sin(tilt)) + pan

        For tilt = 0 and no distortion this is atan2(-(u - cx), fx) + pan, i.e. eq. A-1 with u
        measured from the principal point and the sign chosen so that left is positive.

        Parameters
        ----------
        u, v : array_like of float
            Pixel coordinates, same shape (any), image frame.

        Returns
        -------
        ndarray of float
            Bearings, radians, the shape of ``u``; not wrapped (pan + a value within +-90°).

        References
        ----------
        Thesis App. A, eq. A-1 and Fig. A.2.
        """
        u, v = _pixel_arrays(u, v)
        if self.distortion is None:
            du = u - self.cx
            dv = (v - self.cy) * (self.fx / self.fy)
            return self.pan + np.arctan2(
                -du, self.fx * math.cos(self.tilt) + dv * math.sin(self.tilt)
            )
        xn, yn = self._normalised(u, v)
        return self.pan + np.arctan2(-xn, math.cos(self.tilt) + yn * math.sin(self.tilt))

    def elevations(self, u, v) -> np.ndarray:
        """Vertical angles of the rays through pixels, radians, upward positive.

        The ray's angle above the floor's plane in the vehicle frame (tilt and distortion
        included, :meth:`rays`): asin of its up component. A mark of height z seen at
        horizontal range rho from a camera at ``mount_height`` h has the elevation
        atan2(z - h, rho).

        Parameters
        ----------
        u, v : array_like of float
            Pixel coordinates, same shape.

        Returns
        -------
        ndarray of float
            Radians, the shape of ``u``.
        """
        rays = self.rays(u, v)
        return np.arcsin(np.clip(rays[..., 2], -1.0, 1.0))

    def rays(self, u, v) -> np.ndarray:
        """Unit direction vectors of the rays through pixels, vehicle frame (x fwd, y left, z up).

        Parameters
        ----------
        u, v : array_like of float
            Pixel coordinates, same shape.

        Returns
        -------
        ndarray, shape ``u.shape + (3,)``
            Unit vectors; the bearing is atan2(y, x), the elevation asin(z).
        """
        u, v = _pixel_arrays(u, v)
        xn, yn = self._normalised(u, v)
        ct, st = math.cos(self.tilt), math.sin(self.tilt)
        # Camera axes in the tilted, unpanned vehicle frame: x_c -> -y, y_c -> (st, 0, -ct),
        # z_c -> (ct, 0, st).
        fwd = ct + yn * st
        left = -xn
        up = st - yn * ct
        cp, sp = math.cos(self.pan), math.sin(self.pan)
        rays = np.stack([cp * fwd - sp * left, sp * fwd + cp * left, up], axis=-1)
        return rays / np.linalg.norm(rays, axis=-1, keepdims=True)

    def project(self, points_vehicle, *, height: float = 0.0) -> np.ndarray:
        """Pixels of 3-D points given in the vehicle frame; the inverse of :meth:`rays`.

        Parameters
        ----------
        points_vehicle : array_like, shape (..., 3)
            Points (x forward, y left, z up), metres, in the vehicle frame whose origin is on the
            floor below the camera's optical centre.
        height : float, keyword only
            Height of the camera's optical centre above that origin, metres.

        Returns
        -------
        ndarray, shape (..., 2)
            (u, v) pixels, distortion applied. Points behind the camera (or in its plane) give
            NaN. Points outside the image are projected all the same.
        """
        pts = np.asarray(points_vehicle, dtype=float)
        if pts.shape[-1:] != (3,):
            raise ValueError(
                f"The parameter `points_vehicle` must have shape (..., 3), got {pts.shape}"
            )
        height = check_number(height, "height")
        cam = self._to_camera(pts.reshape(-1, 3) - np.array([0.0, 0.0, height]))
        behind = ~(cam[:, 2] > 0)
        if self.distortion is None:
            with np.errstate(divide="ignore", invalid="ignore"):
                uv = np.stack(
                    [
                        self.cx + self.fx * cam[:, 0] / cam[:, 2],
                        self.cy + self.fy * cam[:, 1] / cam[:, 2],
                    ],
                    axis=-1,
                )
        else:
            safe = np.where(behind[:, None], np.array([0.0, 0.0, 1.0]), cam)
            uv, _ = cv2.projectPoints(
                safe.reshape(-1, 1, 3),
                np.zeros(3),
                np.zeros(3),
                self.matrix,
                np.asarray(self.distortion, dtype=float),
            )
            uv = uv.reshape(-1, 2)
        uv = np.where(behind[:, None], np.nan, uv)
        return uv.reshape(pts.shape[:-1] + (2,))

    def in_image(self, u, v) -> np.ndarray:
        """Whether pixel coordinates lie on the image, -0.5 <= u < width - 0.5 and likewise v."""
        u, v = _pixel_arrays(u, v)
        return (u >= -0.5) & (u < self.width - 0.5) & (v >= -0.5) & (v < self.height - 0.5)

    def _normalised(self, u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self.distortion is None:
            return (u - self.cx) / self.fx, (v - self.cy) / self.fy
        src = np.stack([u.ravel(), v.ravel()], axis=-1).reshape(-1, 1, 2)
        dst = cv2.undistortPoints(
            src,
            self.matrix,
            np.asarray(self.distortion, dtype=float),
            criteria=_UNDISTORT_CRITERIA,
        ).reshape(-1, 2)
        return dst[:, 0].reshape(u.shape), dst[:, 1].reshape(u.shape)

    def _to_camera(self, p: np.ndarray) -> np.ndarray:
        cp, sp = math.cos(self.pan), math.sin(self.pan)
        fwd = cp * p[:, 0] + sp * p[:, 1]
        left = -sp * p[:, 0] + cp * p[:, 1]
        up = p[:, 2]
        ct, st = math.cos(self.tilt), math.sin(self.tilt)
        return np.stack([-left, st * fwd - ct * up, ct * fwd + st * up], axis=-1)


def _pixel_arrays(u, v) -> tuple[np.ndarray, np.ndarray]:
    u = np.asarray(u, dtype=float)
    v = np.asarray(v, dtype=float)
    if u.shape != v.shape:
        raise ValueError(
            f"The parameters `u` and `v` must have the same shape, got {u.shape} and {v.shape}"
        )
    if not (np.all(np.isfinite(u)) and np.all(np.isfinite(v))):
        raise ValueError("The parameters `u` and `v` must be finite")
    return u, v


def _check_distortion(distortion) -> tuple[float, ...] | None:
    if distortion is None:
        return None
    try:
        values = tuple(float(c) for c in distortion)
    except (TypeError, ValueError):
        raise TypeError(
            f"The parameter `distortion` must be a sequence of numbers, got {distortion!r}"
        ) from None
    if len(values) == 0:
        return None
    if len(values) not in DISTORTION_LENGTHS:
        raise ValueError(
            f"The parameter `distortion` must have 4, 5, 8, 12 or 14 coefficients, got "
            f"{len(values)}"
        )
    if not all(math.isfinite(c) for c in values):
        raise ValueError(f"The parameter `distortion` must be finite, got {values}")
    if not any(values):
        return None
    return values


def _file_number(path, data: dict, key: str, *, positive=False, nonnegative=False) -> float:
    value = data[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{path}: key `{key}` must be a finite number, got {value!r}")
    if positive and value <= 0:
        raise ValueError(f"{path}: key `{key}` must be positive, got {value!r}")
    if nonnegative and value < 0:
        raise ValueError(f"{path}: key `{key}` must be zero or positive, got {value!r}")
    return float(value)


def _file_int(path, data: dict, key: str) -> int:
    value = data[key]
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(f"{path}: key `{key}` must be a positive integer (pixels), got {value!r}")
    return value


def _file_distortion(path, value) -> tuple[float, ...] | None:
    if value is None:
        return None
    if not isinstance(value, list):
        raise ValueError(
            f"{path}: key `distortion` must be a list of 4, 5, 8, 12 or 14 numbers, got {value!r}"
        )
    for i, c in enumerate(value):
        if isinstance(c, bool) or not isinstance(c, (int, float)) or not math.isfinite(c):
            raise ValueError(f"{path}: key `distortion[{i}]` must be a finite number, got {c!r}")
    if value and len(value) not in DISTORTION_LENGTHS:
        raise ValueError(
            f"{path}: key `distortion` must have 4, 5, 8, 12 or 14 coefficients, got {len(value)}"
        )
    return tuple(float(c) for c in value) or None
