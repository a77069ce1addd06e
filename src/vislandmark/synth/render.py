"""Rendering: the frame a camera sees of a scene, and the readings its sensor gives.

:func:`render` draws every surface's reflectance map box-filtered over one pixel's footprint
(exactly, from its rectangles), warps it into the image by its plane-to-image homography
(``cv2.warpPerspective``, linear, two texels a pixel) and composites the surfaces back to front.
The light then gives object brightness

    O = EXPOSURE · reflectance · illumination        (EXPOSURE = 280, so white 0.85 gives 238)

and :func:`sensor` turns it into readings as the thesis's camera did: the response of Table 4.1,
the analogue bandwidth blur (edges over 5 pixels along rows and 3 down columns, §6.5.2), Gaussian
noise, saturation and 8-bit (or 10-bit, §7.1.1) quantisation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from .._validate import check_choice, check_int, check_number, check_type
from ..pose import Camera
from .geometry import NEAR, Canvas, camera_pose
from .marks import (
    MARKS,
    SHADOW_GAIN,
    Grid,
    Patch,
    clutter_patches,
    face_axes,
    mark_patches,
    noise_field,
    paint,
    sample_noise,
)
from .response import EXPOSURE, fast_response
from .scene import Frame, Light, MarkInstance, Scene, Viewpoint, Wall
from .truth import mark_truth

__all__ = ["render", "render_mark"]

MAX_TEXTURE = 2048
"""Largest texture side drawn for one surface, texels."""

OVERSAMPLE = 2.0
"""Texels per pixel footprint along each face axis (walls and the floor: 1)."""


def render(
    scene: Scene,
    view: Viewpoint,
    *,
    illumination: float = 1.0,
    light: Light | None = None,
    noise: float = 1.0,
    bits: int = 8,
    seed: int = 0,
    blur_px: float = 0.0,
) -> Frame:
    """Render the camera's frame of a scene, with the ground truth of every mark in view.

    Parameters
    ----------
    scene : Scene
    view : Viewpoint
    illumination : float
        Global illumination level, ×1 nominal (0.35: thesis App. D.1; 1.4: App. D.3), 0.01..20.
    light : Light or None
        A directional light from one side (rims and shadows of raised marks), or none.
    noise : float
        Standard deviation of the sensor noise, reading levels (8-bit or 10-bit units), 0..50.
    bits : {8, 10}
        Grabber depth: uint8 0..255, or uint16 0..1023 with the response scaled ×1023/255.
    seed : int
        Seed of the noise (numpy Generator); the scene itself does not change with it.
    blur_px : float
        Horizontal motion blur, pixels, 0..100: the length of the smear of a point during the
        exposure (the camera turning at ω rad/s for an exposure of t s smears ω·t·fx pixels;
        30°/s for 1/60 s on the thesis camera is about 8 px). 0, the default, is none.

    Returns
    -------
    Frame

    Notes
    -----
    1. Each visible surface is clipped to the view frustum; its reflectance map and coverage are
       drawn on a texel grid of two texels per pixel footprint (one for walls and the floor),
       each texel the exact mean over a pixel-sized box; multiplied by the wall's texture and
       illumination gradient; and warped (premultiplied, linear) by the homography
       K·[R·a, R·b, R·(c − C)] from the face to the image.
    2. Surfaces are composited in painter's order: farthest first; what hangs on a wall is drawn
       just after it (clutter, then shadows, then marks).
    3. O = EXPOSURE · illumination · (composite); with lens distortion the composite is remapped;
       with ``blur_px`` it is averaged along rows over a centred box ``blur_px`` long (the
       ground truth is the mark's place at mid-exposure).
    4. Reading = response(O); blurred by a Gaussian of sigma 1.0 px along rows (5 taps) and
       0.6 px down columns (3 taps); noise added; clipped to 0..255 (or 1023) and rounded.
    """
    check_type(scene, "scene", Scene)
    check_type(view, "view", Viewpoint)
    illumination = check_number(illumination, "illumination", low=0.01, high=20.0)
    check_type(light, "light", Light, optional=True)
    noise = check_number(noise, "noise", low=0.0, high=50.0)
    check_choice(bits, "bits", (8, 10))
    seed = check_int(seed, "seed", low=0)
    blur_px = check_number(blur_px, "blur_px", low=0.0, high=100.0)

    cam = view.camera
    rot, origin = camera_pose(view)
    canvas = Canvas.of(cam)
    radiance = np.full((canvas.height, canvas.width), scene.background, np.float32)
    for surf in in_painter_order(surfaces(scene, light), rot, origin, canvas):
        draw(radiance, surf, rot, origin, canvas)
    radiance *= np.float32(EXPOSURE * illumination)
    if canvas.map_x is not None:
        radiance = cv2.remap(
            radiance, canvas.map_x, canvas.map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE
        )
    if blur_px > 0:
        radiance = motion_blur(radiance, blur_px)
    image = sensor(radiance, noise=noise, bits=bits, seed=seed)
    truth = [t for m in scene.marks if (t := mark_truth(m, rot, origin, cam, view)) is not None]
    return Frame(image, truth, view, bits)


def render_mark(
    mark: str,
    distance: float,
    *,
    pan: float = 0.0,
    tilt: float = 0.0,
    slant: float = 0.0,
    roll: float = 0.0,
    illumination: float = 1.0,
    noise: float = 1.0,
    bits: int = 8,
    seed: int = 0,
    wall: float | None = None,
    light: Light | None = None,
    camera: Camera | None = None,
    blur_px: float = 0.0,
) -> Frame:
    """One mark on a plain wall straight ahead of the camera, for tests.

    The camera stands at the origin 1.0 m above the floor looking along +x; the mark's centre is
    at (distance, 0, 1.0) on a wall 20 m wide and 6 m tall facing the camera, turned by ``slant``
    about the vertical through the mark.

    Parameters
    ----------
    mark : str
        A key of :data:`MARKS`.
    distance : float
        Camera to mark centre, metres, 0.2..100.
    pan, tilt : float
        Camera mount angles, degrees (pan left positive, tilt up positive).
    slant : float
        Wall (and mark) turned about the vertical axis, degrees counter-clockwise seen from above,
        −80..80.
    roll : float
        The mark's in-plane rotation, degrees, counter-clockwise as seen facing it.
    illumination, noise, bits, seed, light, blur_px
        As :func:`render`.
    wall : float, optional
        Wall reflectance; by default the mark model's usual wall (0.22, a mid-gray factory wall;
        0.80 for the blackboard).
    camera : Camera or None
        Intrinsics; None is the thesis camera.

    Returns
    -------
    Frame
    """
    check_choice(mark, "mark", tuple(MARKS))
    distance = check_number(distance, "distance", low=0.2, high=100.0)
    slant = check_number(slant, "slant", low=-80.0, high=80.0)
    pan = check_number(pan, "pan", low=-180.0, high=180.0)
    tilt = check_number(tilt, "tilt", low=-90.0, high=90.0)
    wall = MARKS[mark].wall if wall is None else check_number(wall, "wall", low=0.0, high=1.5)
    facing = 180.0 + slant
    scene = Scene(
        walls=(Wall((distance, 0.0, 1.0), facing, 20.0, 6.0, wall),),
        marks=(MarkInstance(mark, (distance, 0.0, 1.0), facing, roll),),
        floor=None,
        name=f"{mark} at {distance:g} m",
    )
    view = Viewpoint(0.0, 0.0, 0.0, 1.0, math.radians(pan), math.radians(tilt), camera)
    return render(
        scene,
        view,
        illumination=illumination,
        light=light,
        noise=noise,
        bits=bits,
        seed=seed,
        blur_px=blur_px,
    )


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
        out.extend(_mark_surfaces(m, light))
    _resolve_hosts(out, n_fixed, n_hosts)
    return out


def _mark_surfaces(m, light: Light | None) -> list[Surface]:
    """A mark's surface, after the shadow it casts when it stands off its wall and is lit
    from the side."""
    model = m.model
    a, b = face_axes(m.facing, m.roll)
    centre = np.array(m.centre, float)
    out: list[Surface] = []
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
        half_w, half_h = model.width / 2, model.height / 2
        out.append(
            Surface(
                shadow_centre,
                a,
                b,
                model.width,
                model.height,
                [Patch((-half_w, -half_h, half_w, half_h), 1.0)],
                multiply=1.0 - SHADOW_GAIN * light.strength,
                layer=2,
            )
        )
    out.append(Surface(centre, a, b, model.width, model.height, mark_patches(model, lit), layer=3))
    return out


def _resolve_hosts(out: list[Surface], n_fixed: int, n_hosts: int) -> None:
    """Give each surface after the first ``n_fixed`` the surface it hangs on (among the first
    ``n_hosts``), and each hung surface its outermost host's light gradient."""
    for i in range(n_fixed, len(out)):
        out[i].host = _find_host(out[i], out[:n_hosts], exclude=i)
    for s in out:
        host = s
        while host.host is not None:
            host = out[host.host]
        if host is not s and host.gradient is not None:
            s.gradient = host.gradient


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


def motion_blur(radiance: np.ndarray, length: float) -> np.ndarray:
    """``radiance`` averaged along rows over a centred box ``length`` pixels long (> 0): each
    tap weighs the part of its pixel inside the box; the image's ends are repeated."""
    half = 0.5 * length
    reach = math.ceil(half - 0.5)
    taps = np.arange(-reach, reach + 1, dtype=np.float64)
    weights = np.clip(np.minimum(taps + 0.5, half) - np.maximum(taps - 0.5, -half), 0.0, None)
    kernel = (weights / weights.sum()).astype(np.float32)[None, :]
    return cv2.filter2D(radiance, -1, kernel, borderType=cv2.BORDER_REPLICATE)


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
