"""Rendering internals of :mod:`vislandmark.synth`: camera pose, surfaces, clipping, warping and
the sensor. Nothing here is public API."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import cv2
import numpy as np

from .marks import (
    SHADOW_GAIN,
    Grid,
    Patch,
    clutter_patches,
    mark_patches,
    noise_field,
    paint,
    sample_noise,
)
from .response import fast_response

if TYPE_CHECKING:
    from ..pose.camera import Camera
    from .scene import Light, Scene, Viewpoint

NEAR = 0.05
"""Surfaces closer to the camera than this (metres, along the optical axis) are not drawn."""

MAX_TEXTURE = 2048
"""Largest texture side drawn for one surface, texels."""

OVERSAMPLE = 2.0
"""Texels per pixel footprint along each face axis (walls and the floor: 1)."""


def camera_pose(view: Viewpoint) -> tuple[np.ndarray, np.ndarray]:
    """World-to-camera rotation (rows: right, down, forward) and the camera position."""
    yaw = view.heading + view.camera.pan
    tilt = view.camera.tilt
    fwd = np.array([math.cos(yaw) * math.cos(tilt), math.sin(yaw) * math.cos(tilt), math.sin(tilt)])
    right = np.array([math.sin(yaw), -math.cos(yaw), 0.0])
    down = np.cross(fwd, right)
    return np.stack([right, down, fwd]), np.array([view.x, view.y, view.height])


def face_axes(facing: float, roll: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """World directions of a vertical face's x (right) and y (down) axes, rolled by ``roll``."""
    phi, rho = math.radians(facing), math.radians(roll)
    ex = np.array([-math.sin(phi), math.cos(phi), 0.0])
    ey = np.array([0.0, 0.0, -1.0])
    return math.cos(rho) * ex - math.sin(rho) * ey, math.sin(rho) * ex + math.cos(rho) * ey


@dataclass(frozen=True, eq=False)
class Canvas:
    """The ideal (undistorted) image the surfaces are drawn in, and the remap to the camera's."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    map_x: np.ndarray | None = None
    map_y: np.ndarray | None = None

    @property
    def matrix(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @staticmethod
    def of(cam: Camera) -> Canvas:
        dist = tuple(float(d) for d in cam.distortion) if cam.distortion else ()
        return _canvas(
            int(cam.width),
            int(cam.height),
            float(cam.fx),
            float(cam.fy),
            float(cam.cx),
            float(cam.cy),
            dist,
        )


@functools.lru_cache(maxsize=16)
def _canvas(w: int, h: int, fx: float, fy: float, cx: float, cy: float, dist: tuple) -> Canvas:
    if not any(dist):
        return Canvas(w, h, fx, fy, cx, cy)
    k = np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])
    vv, uu = np.mgrid[0:h, 0:w].astype(np.float64)
    pts = np.stack([uu.ravel(), vv.ravel()], axis=1).reshape(-1, 1, 2)
    ideal = cv2.undistortPoints(pts, k, np.array(dist)).reshape(h, w, 2)
    iu = ideal[..., 0] * fx + cx
    iv = ideal[..., 1] * fy + cy
    pad_l = max(0, math.ceil(-iu.min()) + 2)
    pad_t = max(0, math.ceil(-iv.min()) + 2)
    width = max(w, math.ceil(iu.max()) + 3) + pad_l
    height = max(h, math.ceil(iv.max()) + 3) + pad_t
    return Canvas(
        width,
        height,
        fx,
        fy,
        cx + pad_l,
        cy + pad_t,
        (iu + pad_l).astype(np.float32),
        (iv + pad_t).astype(np.float32),
    )


def project(points_cam: np.ndarray, cam: Camera) -> np.ndarray:
    """Pixel coordinates (N, 2) of camera-frame points (N, 3), with the camera's distortion."""
    x = points_cam[:, 0] / points_cam[:, 2]
    y = points_cam[:, 1] / points_cam[:, 2]
    if cam.distortion is not None and any(cam.distortion):
        d = list(cam.distortion) + [0.0] * 5
        k1, k2, p1, p2, k3 = (float(v) for v in d[:5])
        r2 = x * x + y * y
        radial = 1 + k1 * r2 + k2 * r2 * r2 + k3 * r2 * r2 * r2
        x, y = (
            x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x),
            y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y,
        )
    return np.stack([cam.cx + cam.fx * x, cam.cy + cam.fy * y], axis=1)


# ---------------------------------------------------------------------------------------------
# Surfaces


@dataclass(eq=False)
class Surface:
    centre: np.ndarray
    a: np.ndarray  # world direction of face x
    b: np.ndarray  # world direction of face y
    width: float
    height: float
    patches: list[Patch]
    noise: tuple[float, int] | None = None  # (amplitude, seed)
    multiply: float | None = None  # a shadow: the composite is multiplied by this under it
    layer: int = 0
    host: int | None = None
    gradient: tuple[float, np.ndarray, np.ndarray] | None = None  # (g, wall centre, wall x)
    key: float = 0.0
    clip: tuple | None = field(default=None, repr=False)

    oversample: float = OVERSAMPLE
    normal: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self.normal = np.cross(self.b, self.a)


def surfaces(scene: Scene, light: Light | None) -> list[Surface]:
    """Every surface of the scene, with hosts (what a surface hangs on) resolved."""
    out: list[Surface] = []
    for w in scene.walls:
        a, b = face_axes(w.facing)
        out.append(
            Surface(
                np.array(w.centre, float),
                a,
                b,
                w.width,
                w.height,
                [Patch((-w.width / 2, -w.height / 2, w.width / 2, w.height / 2), w.reflectance)],
                noise=(w.texture, w.seed),
                oversample=1.0,
                gradient=(w.gradient, np.array(w.centre, float), a) if w.gradient else None,
            )
        )
    if scene.floor is not None:
        out.append(_floor(scene))
    n_fixed = len(out)
    for c in scene.clutter:
        a, b = face_axes(c.facing, c.roll)
        out.append(
            Surface(
                np.array(c.centre, float),
                a,
                b,
                c.width,
                c.height,
                clutter_patches(c.kind, c.width, c.height, c.reflectance, c.seed),
                layer=1,
            )
        )
    n_hosts = len(out)
    for m in scene.marks:
        model = m.model
        a, b = face_axes(m.facing, m.roll)
        centre = np.array(m.centre, float)
        lit = None
        if light is not None and model.depth > 0:
            sign = -1.0 if light.side == "left" else 1.0
            rho = math.radians(m.roll)
            lx, ly = sign * light.strength, 0.0
            lit = (lx * math.cos(rho) - ly * math.sin(rho), lx * math.sin(rho) + ly * math.cos(rho))
            ex, _ = face_axes(m.facing)
            normal = np.cross(b, a)
            reach = model.depth * math.tan(math.radians(light.angle))
            shadow_centre = centre - model.depth * normal - sign * reach * ex
            out.append(
                Surface(
                    shadow_centre,
                    a,
                    b,
                    model.width,
                    model.height,
                    [
                        Patch(
                            (
                                -model.width / 2,
                                -model.height / 2,
                                model.width / 2,
                                model.height / 2,
                            ),
                            1.0,
                        )
                    ],
                    multiply=1.0 - SHADOW_GAIN * light.strength,
                    layer=2,
                )
            )
        out.append(
            Surface(centre, a, b, model.width, model.height, mark_patches(model, lit), layer=3)
        )
    for i in range(n_fixed, len(out)):
        out[i].host = _find_host(out[i], out[:n_hosts], exclude=i)
    for s in out:
        host = s
        while host.host is not None:
            host = out[host.host]
        if host is not s and host.gradient is not None:
            s.gradient = host.gradient
    return out


def _floor(scene: Scene) -> Surface:
    """The plane z = 0 under the walls' footprint (40 m square round the origin without walls)."""
    ends = []
    for w in scene.walls:
        ex, _ = face_axes(w.facing)
        for sign in (-1.0, 1.0):
            ends.append(np.array(w.centre[:2]) + sign * w.width / 2 * ex[:2])
    if ends:
        (x0, y0), (x1, y1) = np.min(ends, axis=0), np.max(ends, axis=0)
    else:
        x0, x1, y0, y1 = -20.0, 20.0, -20.0, 20.0
    centre = np.array([(x0 + x1) / 2, (y0 + y1) / 2, 0.0])
    a, b = np.array([0.0, 1.0, 0.0]), np.array([1.0, 0.0, 0.0])
    w, h = max(y1 - y0, 0.1), max(x1 - x0, 0.1)
    return Surface(
        centre,
        a,
        b,
        w,
        h,
        [Patch((-w / 2, -h / 2, w / 2, h / 2), scene.floor)],
        noise=(0.05, 7),
        oversample=1.0,
    )


def _find_host(s: Surface, hosts: list[Surface], exclude: int) -> int | None:
    """Index of the surface ``s`` hangs on: the one whose plane holds its back and whose outline
    holds its centre (clutter before walls, nearest plane first)."""
    n = s.normal
    best, best_gap = None, 0.05
    for i in range(len(hosts) - 1, -1, -1):
        h = hosts[i]
        if i == exclude or np.dot(h.normal, n) < 0.999:
            continue
        d = s.centre - h.centre
        gap = abs(float(np.dot(d, h.normal)))
        if gap > best_gap:
            continue
        if abs(np.dot(d, h.a)) <= h.width / 2 and abs(np.dot(d, h.b)) <= h.height / 2:
            best, best_gap = i, gap
    return best


def in_painter_order(
    items: list[Surface], rot: np.ndarray, origin: np.ndarray, canvas: Canvas
) -> list[Surface]:
    """The visible surfaces, clipped to the view, in painter's order (farthest first)."""
    visible = {}
    for i, s in enumerate(items):
        if np.dot(s.normal, origin - s.centre) <= 0:
            continue
        s.clip = _clip(s, rot, origin, canvas)
        if s.clip is not None:
            visible[i] = s
    for s in visible.values():
        cam_pts = s.clip[0]
        s.key = float(np.linalg.norm(cam_pts.mean(axis=0)))
    for s in visible.values():
        host, depth = s, 0
        while host.host is not None and host.host in visible:
            host = items[host.host]
            depth += 1
        if host is not s:
            s.key = host.key - 1e-3 * s.layer - 1e-4 * depth
    return sorted(visible.values(), key=lambda s: -s.key)


def _clip(s: Surface, rot: np.ndarray, origin: np.ndarray, canvas: Canvas):
    """Clip the face to the view frustum (with a margin); None when nothing is left.

    Returns (camera-frame vertices (N, 3), face-coordinate vertices (N, 2), any corner behind the
    near plane).
    """
    w, h = s.width / 2, s.height / 2
    face = np.array([[-w, -h], [w, -h], [w, h], [-w, h]])
    world = s.centre + face[:, :1] * s.a + face[:, 1:] * s.b
    cam = (world - origin) @ rot.T
    poly = np.hstack([cam, face])
    m = 4.0
    planes = [
        np.array([0.0, 0.0, 1.0, -NEAR]),
        np.array([canvas.fx, 0.0, canvas.cx + m, 0.0]),
        np.array([-canvas.fx, 0.0, canvas.width - 1 + m - canvas.cx, 0.0]),
        np.array([0.0, canvas.fy, canvas.cy + m, 0.0]),
        np.array([0.0, -canvas.fy, canvas.height - 1 + m - canvas.cy, 0.0]),
    ]
    for p in planes:
        poly = _clip_polygon(poly, p)
        if len(poly) < 3:
            return None
    return poly[:, :3], poly[:, 3:], bool((cam[:, 2] < NEAR).any())


def _clip_polygon(poly: np.ndarray, plane: np.ndarray) -> np.ndarray:
    """Sutherland–Hodgman: keep the part of ``poly`` (rows X, Y, Z, ...) where
    plane[:3]·(X, Y, Z) + plane[3] >= 0."""
    d = poly[:, :3] @ plane[:3] + plane[3]
    out = []
    n = len(poly)
    for i in range(n):
        j = (i + 1) % n
        if d[i] >= 0:
            out.append(poly[i])
        if (d[i] >= 0) != (d[j] >= 0):
            t = d[i] / (d[i] - d[j])
            out.append(poly[i] + t * (poly[j] - poly[i]))
    return np.array(out) if out else np.zeros((0, poly.shape[1]))


def draw(
    radiance: np.ndarray, s: Surface, rot: np.ndarray, origin: np.ndarray, canvas: Canvas
) -> None:
    """Warp one clipped surface into the composite (over, or multiply for a shadow)."""
    cam_pts, face_pts, behind = s.clip
    rel = s.centre - origin
    proj = canvas.matrix @ np.column_stack([rot @ s.a, rot @ s.b, rot @ rel])
    foot_x, foot_y = _footprint(proj, face_pts.mean(axis=0))
    w2, h2 = s.width / 2, s.height / 2
    x0, y0 = face_pts.min(axis=0)
    x1, y1 = face_pts.max(axis=0)
    sx = max(foot_x / s.oversample, (x1 - x0) / MAX_TEXTURE)
    sy = max(foot_y / s.oversample, (y1 - y0) / MAX_TEXTURE)
    x0, x1 = max(x0, -w2) - 2 * foot_x, min(x1, w2) + 2 * foot_x
    y0, y1 = max(y0, -h2) - 2 * foot_y, min(y1, h2) + 2 * foot_y
    grid = Grid(
        x0,
        y0,
        sx,
        sy,
        max(2, math.ceil((x1 - x0) / sx)),
        max(2, math.ceil((y1 - y0) / sy)),
        max(1.0, foot_x / sx),
        max(1.0, foot_y / sy),
    )
    premult, alpha = paint(grid, s.patches)
    xs, ys = grid.centres()
    if behind:
        za, zb, z0 = rot[2] @ s.a, rot[2] @ s.b, rot[2] @ rel
        keep = (z0 + za * xs[None, :] + zb * ys[:, None]) > NEAR
        premult *= keep
        alpha *= keep
    if s.noise is not None and s.noise[0] > 0:
        amp, seed = s.noise
        fld = noise_field(round(s.width, 6), round(s.height, 6), seed)
        premult *= 1.0 + np.float32(amp) * sample_noise(fld, s.width, s.height, grid)
    if s.gradient is not None:
        g, wc, wx = s.gradient
        off = float(np.dot(s.centre - wc, wx))
        gx, gy = float(np.dot(s.a, wx)), float(np.dot(s.b, wx))
        illum = 1.0 + g * (off + gx * xs[None, :] + gy * ys[:, None])
        premult *= np.maximum(illum, 0.0).astype(np.float32)
    u = cam_pts[:, 0] / cam_pts[:, 2] * canvas.fx + canvas.cx
    v = cam_pts[:, 1] / cam_pts[:, 2] * canvas.fy + canvas.cy
    u0, v0 = max(0, math.floor(u.min()) - 3), max(0, math.floor(v.min()) - 3)
    u1 = min(canvas.width, math.ceil(u.max()) + 4)
    v1 = min(canvas.height, math.ceil(v.max()) + 4)
    if u1 <= u0 or v1 <= v0:
        return
    shift = np.array([[1.0, 0.0, -u0], [0.0, 1.0, -v0], [0.0, 0.0, 1.0]])
    hom = shift @ proj @ grid.to_face
    src = alpha if s.multiply is not None else cv2.merge([premult, alpha])
    warped = cv2.warpPerspective(
        src,
        hom,
        (u1 - u0, v1 - v0),
        flags=cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_CONSTANT,
        borderValue=0,
    )
    roi = radiance[v0:v1, u0:u1]
    if s.multiply is not None:
        roi *= 1.0 - np.float32(1.0 - s.multiply) * warped
    else:
        roi *= 1.0 - warped[..., 1]
        roi += warped[..., 0]


def _footprint(proj: np.ndarray, at: np.ndarray) -> tuple[float, float]:
    """Extent (metres along face x and y) of one pixel's footprint on the face near ``at``."""
    p = proj @ np.array([at[0], at[1], 1.0])
    jac = (proj[:2, :2] * p[2] - np.outer(p[:2], proj[2, :2])) / (p[2] * p[2])
    inv = np.abs(np.linalg.inv(jac))
    return float(inv[0].sum()), float(inv[1].sum())


def sensor(brightness: np.ndarray, *, noise: float, bits: int, seed: int) -> np.ndarray:
    """Readings of a brightness image: response, analogue blur, noise, saturation, quantisation."""
    reading = fast_response(brightness)
    top = 255.0 if bits == 8 else 1023.0
    if bits == 10:
        reading *= np.float32(1023.0 / 255.0)
    reading = cv2.GaussianBlur(
        reading, (5, 3), sigmaX=1.0, sigmaY=0.6, borderType=cv2.BORDER_REPLICATE
    )
    if noise > 0:
        rng = np.random.default_rng(seed)
        reading += np.float32(noise) * rng.standard_normal(reading.shape, dtype=np.float32)
    np.clip(reading, 0.0, top, out=reading)
    np.rint(reading, out=reading)
    return reading.astype(np.uint8 if bits == 8 else np.uint16)
