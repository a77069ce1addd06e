"""Mark and clutter models of the simulator, and the rasterisation of planar textures.

A face is described in its own coordinates: origin at its centre, x to the right and y down as
seen facing it, metres. Its texture is a reflectance map drawn from axis-aligned rectangles with
exact area coverage (a box filter, the limit of infinite supersampling).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import cv2
import numpy as np

from .._validate import check_choice, check_number

Rect = tuple[float, float, float, float]


@dataclass(frozen=True)
class Patch:
    """A filled rectangle on a face.

    Parameters
    ----------
    region : (x0, y0, x1, y1)
        Face coordinates, metres, x0 < x1, y0 < y1.
    reflectance : float
        0..1 (a little above 1 stands for a shiny or lit surface).
    """

    region: Rect
    reflectance: float


@dataclass(frozen=True)
class Feature:
    """A part of a mark that a target file recognises.

    Parameters
    ----------
    target : str
        Name of the target (``name`` in its target information file).
    region : (x0, y0, x1, y1)
        The feature's region on the mark face, metres.
    roll : float
        Roll of the mark (degrees, counter-clockwise as seen facing it) at which the feature reads
        along image rows; a mark placed within ±20° of it shows the feature.
    point : (x, y)
        The point of the mark face, metres from its centre (x right, y down), that the target's
        detections report as their ``center`` (its ``anchor``): where the mark is surveyed on
        a map. The centre for every built-in mark but the blackboard, whose target finds its
        top-left corner.
    """

    target: str
    region: Rect
    roll: float = 0.0
    point: tuple[float, float] = (0.0, 0.0)


@dataclass(frozen=True)
class MarkModel:
    """A guide mark: its size, the rectangles drawn on it and the features the targets read.

    Parameters
    ----------
    name : str
        Model name (a key of :data:`MARKS`).
    width, height : float
        Outline, metres.
    reflectance : float
        Reflectance of the ground (card, plate, board).
    patches : tuple of Patch
        Rectangles drawn over the ground in order.
    features : tuple of Feature
        The parts the built-in targets recognise.
    depth : float
        How far the face stands out from the wall, metres (0 for a flat card). A raised mark casts a
        shadow of this width under a directional light.
    rim : float
        Width of the bevelled rim on all four sides, metres (0: none). The rim faces outwards and
        its brightness follows the directional light.
    wall : float
        Reflectance of the wall it is usually mounted on.
    description : str
        One line for the docs.
    """

    name: str
    width: float
    height: float
    reflectance: float
    patches: tuple[Patch, ...]
    features: tuple[Feature, ...]
    depth: float = 0.0
    rim: float = 0.0
    wall: float = 0.22
    description: str = ""

    @property
    def targets(self) -> tuple[str, ...]:
        """Names of the targets of its features."""
        return tuple(f.target for f in self.features)


def _wall_plate(
    name: str,
    size: tuple[float, float],
    openings: tuple[Patch, ...],
    feature: tuple[float, float, float, float],
    description: str,
) -> MarkModel:
    """An electrical wall plate, the switch plate's or the outlet's: reflectance 0.80, raised
    6 mm from the wall with a 4 mm bevelled rim, its dark ``openings`` drawn on it and one
    feature of the target of its ``name`` at ``feature`` (x0, y0, x1, y1), metres."""
    width, height = size
    return MarkModel(
        name,
        width,
        height,
        0.80,
        openings,
        (Feature(name, feature),),
        depth=0.006,
        rim=0.004,
        description=description,
    )


S = 0.0508  # 2 inches

MARKS: dict[str, MarkModel] = {
    "gray-squares": MarkModel(
        "gray-squares",
        0.1524,
        0.1524,
        0.85,
        (
            Patch((-S, -S, 0, 0), 0.08),
            Patch((0, -S, S, 0), 0.26),
            Patch((-S, 0, 0, S), 0.50),
            Patch((0, 0, S, S), 0.14),
        ),
        (
            Feature("gray-squares-a", (-S, -S, S, 0)),
            Feature("gray-squares-b", (0, 0, S, S)),
            Feature("gray-squares-c", (-S, -S, 0, 0), -90.0),
        ),
        description="white 6-inch card with four 2-inch gray squares (thesis §4.3.2, Fig. 6.2)",
    ),
    "switch-plate": _wall_plate(
        "switch-plate",
        (0.070, 0.115),
        (Patch((-0.012, -0.018, 0.012, 0.018), 0.10),),
        (-0.035, -0.018, 0.035, 0.018),
        "single toggle switch plate, raised 6 mm with a 4 mm bevelled rim (Fig. 6.6)",
    ),
    "outlet": _wall_plate(
        "outlet",
        (0.160, 0.100),
        (Patch((-0.053, -0.022, -0.017, 0.022), 0.08), Patch((0.017, -0.022, 0.053, 0.022), 0.08)),
        (-0.080, -0.022, 0.080, 0.022),
        "duplex outlet with two plugs, mounted horizontally (Fig. 6.4, 6.5)",
    ),
    "machine-label": MarkModel(
        "machine-label",
        0.300,
        0.200,
        0.12,
        (
            Patch((-0.050, -0.030, 0.050, 0.030), 0.85),
            Patch((-0.030, -0.0125, -0.005, 0.0125), 0.08),
        ),
        (Feature("machine-label", (-0.050, -0.0125, 0.050, 0.0125)),),
        description="white label with a black logo on a dark machine panel (Fig. 6.8)",
    ),
    "blackboard": MarkModel(
        "blackboard",
        1.20,
        0.90,
        0.20,
        (Patch((-0.56, -0.41, 0.56, 0.41), 0.06),),
        (Feature("blackboard-corner", (-0.60, -0.41, -0.56, 0.41), point=(-0.60, -0.45)),),
        wall=0.80,
        description="black board in a 40 mm wooden frame; the target finds its corner (Fig. 6.7)",
    ),
    "wang-two-bar": MarkModel(
        "wang-two-bar",
        0.127,
        0.178,
        0.85,
        (
            Patch((-0.0381, -0.076, -0.0127, 0.076), 0.08),
            Patch((0.0127, -0.076, 0.0381, 0.076), 0.08),
        ),
        (Feature("wang-two-bar", (-0.0381, -0.076, 0.0381, 0.076)),),
        description="Wang's 5 x 7 inch card with two black bars (thesis §2.2.1)",
    ),
}
"""The mark models, by name."""

RIM_GAIN = 0.6
"""A rim facing the light is brightened by ``1 + RIM_GAIN·k``, one facing away darkened by
``1 − RIM_GAIN·k``, for a directional light of strength k."""

SHADOW_GAIN = 0.7
"""The shadow of a raised mark multiplies the wall's reflectance by ``1 − SHADOW_GAIN·k``."""


def mark_patches(model: MarkModel, light: tuple[float, float] | None = None) -> list[Patch]:
    """The rectangles of a mark in drawing order: ground, rims, patches.

    Parameters
    ----------
    model : MarkModel
        The mark.
    light : (lx, ly) or None
        Direction towards a directional light in the mark's face coordinates, scaled by its
        strength k (e.g. (−0.6, 0) for k = 0.6 from the left of a mark at roll 0).
    """
    w, h, r = model.width / 2, model.height / 2, model.rim
    patches = [Patch((-w, -h, w, h), model.reflectance)]
    if r > 0:
        lx, ly = light if light is not None else (0.0, 0.0)
        rims = (
            ((-w, -h, w, -h + r), (0.0, -1.0)),
            ((-w, h - r, w, h), (0.0, 1.0)),
            ((-w, -h, -w + r, h), (-1.0, 0.0)),
            ((w - r, -h, w, h), (1.0, 0.0)),
        )
        for region, (nx, ny) in rims:
            gain = max(0.0, 1.0 + RIM_GAIN * (nx * lx + ny * ly))
            patches.append(Patch(region, model.reflectance * gain))
    patches.extend(model.patches)
    return patches


def mark_texture(
    mark: str, pixels_per_metre: float = 2000.0, *, light: tuple[float, float] | None = None
) -> np.ndarray:
    """Reflectance map of one mark, front-on, as a float32 image.

    Parameters
    ----------
    mark : str
        A key of :data:`MARKS`.
    pixels_per_metre : float
        Texture resolution, 10..20000 texels per metre.
    light : (lx, ly) or None
        Direction towards a directional light in face coordinates scaled by its strength (see
        :func:`mark_patches`); only rims respond to it.

    Returns
    -------
    ndarray of float32, shape (round(height·ppm), round(width·ppm))
        Reflectances, row 0 at the top of the mark, each texel the area-weighted mean.

    Examples
    --------
    >>> tex = mark_texture("gray-squares", 100.0)
    >>> tex.shape, round(float(tex[0, 0]), 2), round(float(tex[6, 6]), 2)
    ((15, 15), 0.85, 0.08)
    """
    check_choice(mark, "mark", tuple(MARKS))
    ppm = check_number(pixels_per_metre, "pixels_per_metre", low=10.0, high=20000.0)
    model = MARKS[mark]
    nx = max(1, round(model.width * ppm))
    ny = max(1, round(model.height * ppm))
    grid = Grid(-model.width / 2, -model.height / 2, model.width / nx, model.height / ny, nx, ny)
    radiance, alpha = paint(grid, mark_patches(model, light))
    return radiance / np.maximum(alpha, np.float32(1e-6))


@dataclass(frozen=True)
class Grid:
    """A texel grid on a face, with the box filter each texel stands for.

    Texel (i, j) is centred at (x0 + (i + 0.5)·sx, y0 + (j + 0.5)·sy) and holds the mean over a
    box ``filter_x``·sx by ``filter_y``·sy round its centre (1 x 1: the texel's own area).
    """

    x0: float
    y0: float
    sx: float
    sy: float
    nx: int
    ny: int
    filter_x: float = 1.0
    filter_y: float = 1.0

    @property
    def to_face(self) -> np.ndarray:
        """3 x 3 matrix from texel coordinates (centre of texel (i, j) at (i, j)) to the face."""
        return np.array(
            [
                [self.sx, 0.0, self.x0 + 0.5 * self.sx],
                [0.0, self.sy, self.y0 + 0.5 * self.sy],
                [0.0, 0.0, 1.0],
            ]
        )

    def centres(self) -> tuple[np.ndarray, np.ndarray]:
        """Face coordinates of the texel centres along x (nx,) and y (ny,), float32."""
        xs = self.x0 + (np.arange(self.nx, dtype=np.float64) + 0.5) * self.sx
        ys = self.y0 + (np.arange(self.ny, dtype=np.float64) + 0.5) * self.sy
        return xs.astype(np.float32), ys.astype(np.float32)


def _cover(breaks: np.ndarray, origin: float, step: float, n: int, width: float) -> np.ndarray:
    """(n, len(breaks) - 1) fraction of each texel's filter box inside each interval."""
    c = origin + (np.arange(n, dtype=np.float64) + 0.5) * step
    half = 0.5 * width * step
    lo = np.maximum(c[:, None] - half, breaks[None, :-1])
    hi = np.minimum(c[:, None] + half, breaks[None, 1:])
    return (np.clip(hi - lo, 0.0, None) / (2 * half)).astype(np.float32)


def paint(grid: Grid, patches) -> tuple[np.ndarray, np.ndarray]:
    """Box-filtered texture of ``patches`` (drawn in order, later ones on top) on ``grid``.

    The patches' edges cut the face into cells of one reflectance each; the texture is
    CovY · cells · CovXᵀ, where Cov holds each texel's filter-box overlap with each cell, so the
    filtering is exact, abutting patches leave no seam, and a texel half outside every patch
    has coverage 0.5.

    Returns
    -------
    radiance, alpha : ndarray of float32, shape (ny, nx)
        Reflectance premultiplied by coverage, and the coverage 0..1.
    """
    regions = np.array([p.region for p in patches], dtype=np.float64)
    values = np.array([p.reflectance for p in patches], dtype=np.float32)
    xb = np.unique(np.concatenate([regions[:, 0], regions[:, 2]]))
    yb = np.unique(np.concatenate([regions[:, 1], regions[:, 3]]))
    mx, my = (xb[:-1] + xb[1:]) / 2, (yb[:-1] + yb[1:]) / 2
    cells = np.zeros((my.size, mx.size), np.float32)
    covered = np.zeros((my.size, mx.size), bool)
    for (x0, y0, x1, y1), value in zip(regions, values):
        inside = ((my >= y0) & (my <= y1))[:, None] & ((mx >= x0) & (mx <= x1))[None, :]
        cells[inside] = value
        covered |= inside
    cov_x = _cover(xb, grid.x0, grid.sx, grid.nx, grid.filter_x)
    cov_y = _cover(yb, grid.y0, grid.sy, grid.ny, grid.filter_y)
    radiance = cov_y @ (cells @ cov_x.T)
    alpha = cov_y @ (covered.astype(np.float32) @ cov_x.T)
    return radiance, alpha


CLUTTER_KINDS = ("panel", "poster", "door", "window", "box", "line")


def clutter_patches(
    kind: str, width: float, height: float, reflectance: float, seed: int = 0
) -> list[Patch]:
    """Rectangles of a clutter object (not a mark) on its face, in drawing order.

    ``panel`` and ``line`` are plain rectangles; ``poster`` a white margin round blocks of gray
    (chosen by ``seed``); ``door`` a frame 60 mm wide round a leaf with a handle and a kick plate;
    ``window`` a frame round four bright panes; ``box`` a carton with a band of tape and a label.
    """
    w, h = width / 2, height / 2
    ground = [Patch((-w, -h, w, h), reflectance)]
    if kind in ("panel", "line"):
        return ground
    if kind == "poster":
        m = 0.08 * min(width, height)
        rng = np.random.default_rng(seed)
        cols, rows = int(rng.integers(1, 4)), int(rng.integers(2, 5))
        bw, bh = (width - 2 * m) / cols, (height - 2 * m) / rows
        out = [Patch((-w, -h, w, h), 0.85), Patch((-w + m, -h + m, w - m, h - m), reflectance)]
        for r in range(rows):
            for c in range(cols):
                if rng.random() < 0.6:
                    x0, y0 = -w + m + c * bw, -h + m + r * bh
                    inset = 0.1 * min(bw, bh)
                    out.append(
                        Patch(
                            (x0 + inset, y0 + inset, x0 + bw - inset, y0 + bh - inset),
                            float(rng.uniform(0.1, 0.8)),
                        )
                    )
        return out
    if kind == "door":
        f = 0.06
        out = [
            Patch((-w, -h, w, h), 0.55 if reflectance < 0.45 else 0.25),
            Patch((-w + f, -h + f, w - f, h), reflectance),
        ]
        hx = w - f - 0.09
        out.append(Patch((hx - 0.015, -0.02, hx + 0.015, 0.10), 0.12))
        out.append(Patch((-w + f, h - 0.25, w - f, h), min(1.0, reflectance * 1.3)))
        return out
    if kind == "window":
        f, mull = 0.05, 0.03
        out = [Patch((-w, -h, w, h), reflectance)]
        for x0, x1 in ((-w + f, -mull / 2), (mull / 2, w - f)):
            for y0, y1 in ((-h + f, -mull / 2), (mull / 2, h - f)):
                out.append(Patch((x0, y0, x1, y1), 1.05))
        return out
    if kind == "box":
        t = 0.05
        out = ground + [Patch((-w, -t / 2, w, t / 2), min(1.0, reflectance * 1.25))]
        lw, lh = 0.3 * width, 0.18 * height
        out.append(
            Patch(
                (0.1 * width, -h + 0.08 * height, 0.1 * width + lw, -h + 0.08 * height + lh), 0.85
            )
        )
        return out
    check_choice(kind, "kind", CLUTTER_KINDS)
    return ground


@functools.lru_cache(maxsize=64)
def noise_field(width: float, height: float, seed: int, cell: float = 0.12) -> np.ndarray:
    """Smooth random field of unit standard deviation on a face, one sample per ``cell`` metres.

    Sample (j, i) sits at face coordinates (−width/2 + (i − 2)·cell, −height/2 + (j − 2)·cell).
    """
    nx = math.ceil(width / cell) + 5
    ny = math.ceil(height / cell) + 5
    field = np.random.default_rng(seed).standard_normal((ny, nx)).astype(np.float32)
    field = cv2.GaussianBlur(field, (0, 0), 1.5, borderType=cv2.BORDER_REFLECT)
    field /= max(float(field.std()), 1e-6)
    field.setflags(write=False)
    return field


def sample_noise(
    field: np.ndarray, width: float, height: float, grid: Grid, cell: float = 0.12
) -> np.ndarray:
    """Bilinear samples of :func:`noise_field` at the texel centres of ``grid`` (float32)."""
    # texel (i, j) -> field coordinates: ((x0 + (i + 0.5) sx + width/2) / cell + 2, ...)
    m = np.array(
        [
            [grid.sx / cell, 0.0, (grid.x0 + 0.5 * grid.sx + width / 2) / cell + 2],
            [0.0, grid.sy / cell, (grid.y0 + 0.5 * grid.sy + height / 2) / cell + 2],
        ]
    )
    return cv2.warpAffine(
        field,
        m,
        (grid.nx, grid.ny),
        flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
        borderMode=cv2.BORDER_REPLICATE,
    )


def face_axes(facing: float, roll: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """World directions of a vertical face's x (right) and y (down) axes, rolled by ``roll``."""
    phi, rho = math.radians(facing), math.radians(roll)
    ex = np.array([-math.sin(phi), math.cos(phi), 0.0])
    ey = np.array([0.0, 0.0, -1.0])
    return math.cos(rho) * ex - math.sin(rho) * ey, math.sin(rho) * ex + math.cos(rho) * ey
