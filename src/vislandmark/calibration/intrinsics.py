"""Geometric calibration: focal lengths, principal point and lens distortion from a chessboard.

:func:`calibrate_intrinsics` finds the board in photographs of it (``cv2.findChessboardCorners``,
``cv2.cornerSubPix``) and fits the pinhole with distortion (``cv2.calibrateCamera``), as a
:class:`~vislandmark.pose.camera.Camera`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from .._gray import to_gray
from .._validate import check_image, check_int, check_number
from ..pose.camera import Camera
from ._inputs import image_names


@dataclass(frozen=True, eq=False)
class IntrinsicsCalibration:
    """Result of :func:`calibrate_intrinsics`.

    Attributes
    ----------
    camera : Camera
        Intrinsics, distortion (k1, k2, p1, p2, k3), image size; ``camera.rms`` the RMS
        reprojection error over every corner, pixels.
    errors : dict of str to float
        RMS reprojection error of each image used, pixels.
    used : tuple of str
        The images the board was found in.
    rejected : tuple of str
        The images the board was not found in (left out).
    """

    camera: Camera
    errors: dict[str, float]
    used: tuple[str, ...]
    rejected: tuple[str, ...]

    @property
    def rms(self) -> float:
        """RMS reprojection error over every corner, pixels."""
        return float(self.camera.rms)

    def save(self, path: str | Path) -> None:
        """Write the camera as a YAML intrinsics file (:meth:`Camera.save`)."""
        self.camera.save(path)


def calibrate_intrinsics(
    images: Sequence[np.ndarray],
    board: tuple[int, int] = (9, 6),
    square: float = 0.025,
    *,
    names: Sequence[str] | None = None,
    fix_k3: bool = False,
    name: str = "",
) -> IntrinsicsCalibration:
    """Calibrate focal lengths, principal point and distortion from photographs of a chessboard.

    Parameters
    ----------
    images : sequence of ndarray, shape (H, W) or (H, W, 3)
        Photographs of a flat chessboard in different poses, one size; gray or BGR, uint8 (uint16
        10-bit frames are scaled to 8 bits).
    board : (columns, rows)
        Inner corners of the board along its two sides (9, 6 for the common 10 x 7 squares).
    square : float
        Side of a square, metres (positive). It sets the unit of the board poses only; the
        intrinsics do not depend on it.
    names : sequence of str or None
        Names of the images for the result and messages; None is "image 0", "image 1", ...
    fix_k3 : bool
        Hold the third radial coefficient k3 at 0 (advised for narrow lenses or few images).
    name : str
        Name of the camera.

    Returns
    -------
    IntrinsicsCalibration

    Raises
    ------
    ValueError
        Fewer than 3 images; images of different sizes; the board found in fewer than 3 images
        (the message lists where it was not found); a bad ``board`` or ``square``.

    Notes
    -----
    1. ``cv2.findChessboardCorners`` (adaptive threshold, normalised image, fast check) in each
       image (:func:`find_board`).
    2. ``cv2.cornerSubPix`` with a window of a quarter of the smallest corner spacing, 2 to 11
       pixels: large enough to reach the corner's saddle, small enough not to reach the
       neighbouring corners (a fixed 11 x 11 window straddles them on a distant board).
    3. ``cv2.calibrateCamera`` on the boards found: the pinhole with (k1, k2, p1, p2, k3).
    """
    board = _check_board(board)
    square = check_number(square, "square", low=1e-9)
    if len(images) < 3:
        raise ValueError(f"The parameter `images` has {len(images)} images; at least 3 are needed")
    names = image_names(names, len(images))
    corners = []
    size = None
    for im, nm in zip(images, names):
        gray = _gray8(im, nm)
        if size is None:
            size = gray.shape
        elif gray.shape != size:
            raise ValueError(
                f"{nm}: {gray.shape[1]} x {gray.shape[0]} pixels, the first image is "
                f"{size[1]} x {size[0]}; every image must have one size"
            )
        corners.append(find_board(gray, board))
    return calibrate_from_corners(
        corners, (size[1], size[0]), board, square, names=names, fix_k3=fix_k3, name=name
    )


def find_board(image: np.ndarray, board: tuple[int, int] = (9, 6)) -> np.ndarray | None:
    """Chessboard corners in one image to sub-pixel accuracy, or None when it is not found.

    Parameters
    ----------
    image : ndarray, shape (H, W), uint8
        Gray image.
    board : (columns, rows)
        Inner corners.

    Returns
    -------
    ndarray of float32, shape (columns·rows, 2) or None
        Corner positions (u, v), pixels, in OpenCV's row-major board order.
    """
    board = _check_board(board)
    image = check_image(image, "image", dtypes=(np.uint8,))
    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE | cv2.CALIB_CB_FAST_CHECK
    found, corners = cv2.findChessboardCorners(image, board, flags=flags)
    if not found:
        return None
    pts = corners.reshape(board[1], board[0], 2)
    spacing = min(
        float(np.linalg.norm(np.diff(pts, axis=1), axis=2).min()),
        float(np.linalg.norm(np.diff(pts, axis=0), axis=2).min()),
    )
    half = int(np.clip(round(spacing / 4.0), 2, 11))
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 1e-3)
    corners = cv2.cornerSubPix(image, corners, (half, half), (-1, -1), criteria)
    return corners.reshape(-1, 2)


def calibrate_from_corners(
    corners: Sequence[np.ndarray | None],
    image_size: tuple[int, int],
    board: tuple[int, int] = (9, 6),
    square: float = 0.025,
    *,
    names: Sequence[str] | None = None,
    fix_k3: bool = False,
    name: str = "",
) -> IntrinsicsCalibration:
    """``cv2.calibrateCamera`` on corners found by :func:`find_board` (None: not found).

    Parameters
    ----------
    corners : sequence of ndarray (columns·rows, 2) or None
        Corners of each image, pixels.
    image_size : (width, height)
        Pixels.
    board, square, names, fix_k3, name
        As :func:`calibrate_intrinsics`.

    Returns
    -------
    IntrinsicsCalibration
    """
    board = _check_board(board)
    square = check_number(square, "square", low=1e-9)
    width = check_int(image_size[0], "image_size[0]", low=1)
    height = check_int(image_size[1], "image_size[1]", low=1)
    names = image_names(names, len(corners))
    used = [i for i, c in enumerate(corners) if c is not None]
    rejected = tuple(names[i] for i, c in enumerate(corners) if c is None)
    if len(used) < 3:
        where = f" (not found in {', '.join(rejected)})" if rejected else ""
        raise ValueError(
            f"the {board[0]} x {board[1]} board was found in {len(used)} of {len(corners)} "
            f"images{where}; at least 3 are needed"
        )
    n = board[0] * board[1]
    obj = np.zeros((n, 3), np.float32)
    obj[:, :2] = np.mgrid[0 : board[0], 0 : board[1]].T.reshape(-1, 2) * square
    img_pts = []
    for i in used:
        c = np.asarray(corners[i], dtype=np.float32).reshape(-1, 2)
        if c.shape[0] != n:
            raise ValueError(f"{names[i]}: {c.shape[0]} corners, the board has {n}")
        img_pts.append(c.reshape(-1, 1, 2))
    flags = cv2.CALIB_FIX_K3 if fix_k3 else 0
    rms, k, dist, rvecs, tvecs = cv2.calibrateCamera(
        [obj] * len(used), img_pts, (width, height), None, None, flags=flags
    )
    errors = {}
    for i, pts, r, t in zip(used, img_pts, rvecs, tvecs):
        proj, _ = cv2.projectPoints(obj, r, t, k, dist)
        errors[names[i]] = float(np.sqrt(np.mean(np.sum((proj - pts) ** 2, axis=2))))
    camera = Camera(
        width,
        height,
        float(k[0, 0]),
        float(k[1, 1]),
        float(k[0, 2]),
        float(k[1, 2]),
        tuple(float(d) for d in dist.ravel()[:5]),
        name=name,
        description=(
            f"calibrated from {len(used)} images of a {board[0]} x {board[1]} chessboard, "
            f"{square * 1000:g} mm squares"
        ),
        rms=float(rms),
    )
    return IntrinsicsCalibration(camera, errors, tuple(names[i] for i in used), rejected)


def _check_board(board) -> tuple[int, int]:
    try:
        cols, rows = board
    except (TypeError, ValueError):
        raise ValueError(
            f"The parameter `board` must be (columns, rows) of inner corners, got {board!r}"
        ) from None
    cols = check_int(cols, "board[0]", low=2)
    rows = check_int(rows, "board[1]", low=2)
    return cols, rows


def _gray8(image, name: str) -> np.ndarray:
    if not isinstance(image, np.ndarray):
        raise TypeError(f"{name}: must be a NumPy array, got {type(image).__name__}")
    image = to_gray(image) if image.ndim == 3 else check_image(image, name)
    if image.dtype == np.uint16:
        image = np.rint(image.astype(np.float32) * np.float32(255.0 / 1023.0)).clip(0, 255)
        image = image.astype(np.uint8)
    return image
