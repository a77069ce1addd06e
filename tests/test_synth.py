"""The simulator: geometry against the pinhole formula, photometry against Table 4.1, the sensor
blur, light and shadow, ground truth, the named scenes and argument checks."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from vislandmark import synth
from vislandmark.pose import Camera, Mark, MarkMap
from vislandmark.synth import (
    EXPOSURE,
    MARKS,
    RESPONSE_TABLE,
    Clutter,
    Light,
    MarkInstance,
    Scene,
    Viewpoint,
    Wall,
    inverse_response,
    lab_scene,
    mark_texture,
    render,
    render_lab,
    render_mark,
    response,
    scene_names,
)

CAM = Camera.thesis()
FX, FY, CX, CY = CAM.fx, CAM.fy, CAM.cx, CAM.cy


def crossings(profile: np.ndarray, level: float) -> np.ndarray:
    """Sub-pixel positions where ``profile`` crosses ``level`` (linear interpolation)."""
    p = profile.astype(float) - level
    i = np.nonzero(np.sign(p[:-1]) * np.sign(p[1:]) < 0)[0]
    return i + p[i] / (p[i] - p[i + 1])


def flat_scene(reflectance: float, panel: tuple | None = None) -> Scene:
    """A wall without texture 3 m ahead, optionally with a plain panel (centre, width, height)."""
    clutter = ()
    if panel is not None:
        (right, z), w, h = panel[0], panel[1], panel[2]
        clutter = (Clutter("panel", (3.0, -right, z), 180.0, w, h, 0.80),)
    return Scene(
        (Wall((3.0, 0.0, 1.0), 180.0, 20.0, 8.0, reflectance, texture=0.0),),
        clutter=clutter,
        floor=None,
    )


# --- camera response ---------------------------------------------------------------------------


def test_response_passes_through_table_4_1(table_4_1):
    np.testing.assert_allclose(response(RESPONSE_TABLE[:, 0]), RESPONSE_TABLE[:, 1], atol=1e-9)
    np.testing.assert_array_equal(RESPONSE_TABLE[:, 1], table_4_1[:, 2])
    np.testing.assert_allclose(
        RESPONSE_TABLE[:, 0], table_4_1[:, 1], atol=0.6
    )  # printed to 2 digits


def test_response_is_monotone_with_linear_toe_and_saturation():
    o = np.linspace(0.0, 400.0, 40001)
    r = response(o)
    assert np.all(np.diff(r) >= 0)
    assert np.all(np.diff(r[o < 255]) > 0)
    assert r[0] == 0.0
    toe = o < RESPONSE_TABLE[-1, 0]
    np.testing.assert_allclose(r[toe], 9.0 * o[toe] / RESPONSE_TABLE[-1, 0])
    assert np.all(r[o >= 255] == 255.0)
    np.testing.assert_allclose(response(o, bits=10), r * 1023 / 255)


def test_inverse_response_round_trips():
    o = np.geomspace(1.0, 250.0, 50)
    np.testing.assert_allclose(inverse_response(response(o)), o, rtol=2e-3)
    np.testing.assert_allclose(inverse_response(response(o, bits=10), bits=10), o, rtol=2e-3)


@pytest.mark.parametrize("illumination", [1.0, 0.3])
def test_flat_patch_reading_follows_the_response(illumination):
    frame = render(flat_scene(0.30), Viewpoint(), illumination=illumination, seed=3)
    patch = frame.image[200:280, 200:300].astype(float)
    expected = response(EXPOSURE * 0.30 * illumination)
    assert abs(patch.mean() - expected) < 0.3
    assert 0.8 < patch.std() < 1.2  # noise of 1 level, quantised


def test_white_card_reads_as_the_exposure_says():
    frame = render_mark("gray-squares", 1.0, noise=0.0)
    u, v = frame.truth[0].center
    card_top = int(round(v - 0.0635 * FY))  # in the card's white margin
    assert abs(int(frame.image[card_top, int(u)]) - response(EXPOSURE * 0.85)) <= 1


# --- geometry ----------------------------------------------------------------------------------


def test_centre_box_bearing_match_the_pinhole_formula():
    heading, pan = 0.12, math.radians(4.0)
    mark = MarkInstance("wang-two-bar", (5.0, 0.9, 1.35), 180.0)
    scene = Scene((Wall((5.0, 0.0, 1.5), 180.0, 12.0, 3.0),), (mark,))
    view = Viewpoint(0.4, 0.2, heading, 1.1, pan=pan)
    t = render(scene, view).truth[0]

    def pixel(p):
        dx, dy, dz = p[0] - 0.4, p[1] - 0.2, p[2] - 1.1
        yaw = heading + pan  # camera frame: X forward, Y left
        x = dx * math.cos(yaw) + dy * math.sin(yaw)
        y = -dx * math.sin(yaw) + dy * math.cos(yaw)
        return CX - FX * y / x, CY - FY * dz / x, x

    u, v, depth = pixel(mark.centre)
    assert t.center == pytest.approx((u, v), abs=0.5)
    assert t.depth == pytest.approx(depth, abs=1e-9)
    # corners: the face's right (as seen facing it) is -y for a mark facing 180 degrees
    w, h = MARKS["wang-two-bar"].width / 2, MARKS["wang-two-bar"].height / 2
    pts = [pixel((5.0, 0.9 + sy * w, 1.35 + sz * h)) for sy in (-1, 1) for sz in (-1, 1)]
    us, vs = [p[0] for p in pts], [p[1] for p in pts]
    assert t.box == pytest.approx((min(us), min(vs), max(us), max(vs)), abs=0.5)
    assert t.distance == pytest.approx(math.dist((0.4, 0.2, 1.1), mark.centre))
    assert t.bearing == pytest.approx(math.atan2(0.7, 4.6) - heading)
    assert CAM.bearing(*t.center) + pan == pytest.approx(t.bearing, abs=1e-3)


def test_tilt_up_moves_a_mark_down_by_fy_tan_tilt():
    t = render_mark("gray-squares", 3.0, tilt=5.0).truth[0]
    assert t.center[1] == pytest.approx(CY + FY * math.tan(math.radians(5.0)), abs=1e-6)
    t = render_mark("gray-squares", 3.0, pan=3.0).truth[0]
    assert t.center[0] == pytest.approx(CX + FX * math.tan(math.radians(3.0)), abs=1e-6)


@pytest.mark.parametrize("distance", [1.3, 2.0, 4.7])
def test_rendered_square_has_the_projected_size(distance):
    # a low-contrast square, so that the response is nearly linear across its edges
    side = 0.2
    scene = Scene(
        (Wall((distance, 0.0, 1.0), 180.0, 12.0, 6.0, 0.30, texture=0.0),),
        clutter=(Clutter("panel", (distance, -0.013, 1.021), 180.0, side, side, 0.36),),
        floor=None,
    )
    img = render(scene, Viewpoint(), noise=0.0).image.astype(float)
    u = CX + FX * 0.013 / distance
    v = CY - FY * 0.021 / distance
    half = (response(EXPOSURE * 0.30) + response(EXPOSURE * 0.36)) / 2
    x = crossings(img[round(v)], half)
    y = crossings(img[:, round(u)], half)
    assert x[1] - x[0] == pytest.approx(side * FX / distance, abs=0.5)
    assert y[1] - y[0] == pytest.approx(side * FY / distance, abs=0.5)
    assert x == pytest.approx([u - side / 2 * FX / distance, u + side / 2 * FX / distance], abs=0.3)
    assert y == pytest.approx([v - side / 2 * FY / distance, v + side / 2 * FY / distance], abs=0.3)


@pytest.mark.parametrize("distance", [1.3, 2.0, 4.7])
def test_rendered_card_has_the_projected_size(distance):
    frame = render_mark("gray-squares", distance, noise=0.0, wall=0.30)
    t = frame.truth[0]
    img = frame.image.astype(float)
    u, v = t.center
    half = (response(EXPOSURE * 0.30) + response(EXPOSURE * 0.85)) / 2
    row = round(v - 0.0635 * FY / distance)  # through the white margin above the squares
    col = round(u - 0.0635 * FX / distance)  # through the left margin
    x = crossings(img[row], half)
    y = crossings(img[:, col], half)
    # Pixels astride an edge of high contrast average the light before the concave response,
    # which moves the half-reading crossing outwards by up to 0.3 px an edge.
    assert x[1] - x[0] == pytest.approx(0.1524 * FX / distance + 0.3, abs=0.35)
    assert y[1] - y[0] == pytest.approx(0.1524 * FY / distance + 0.3, abs=0.35)
    assert (x[0] + x[1]) / 2 == pytest.approx(u, abs=0.25)
    assert (y[0] + y[1]) / 2 == pytest.approx(v, abs=0.25)


def test_slanted_mark_is_drawn_where_the_truth_says():
    frame = render_mark("gray-squares", 1.5, slant=30.0, noise=0.0)
    t = frame.truth[0]
    u, v = t.center
    row = frame.image[int(round(v - 0.0254 * FY / 1.5))].astype(float)  # through Q1 and Q2
    q1, q2 = response(EXPOSURE * 0.08), response(EXPOSURE * 0.26)
    x = crossings(row, (q1 + q2) / 2)
    assert np.min(np.abs(x - u)) < 0.5
    width = t.corners[1][0] - t.corners[0][0]
    assert width < 0.1524 * FX / 1.5 * 0.95  # foreshortened


def test_other_intrinsics_render_at_their_size():
    cam = Camera(640, 512, 800.0, 760.0, 300.0, 270.0)
    frame = render_mark("outlet", 2.0, camera=cam, noise=0.0)
    assert frame.image.shape == (512, 640)
    t = frame.truth[0]
    assert t.center == pytest.approx((300.0, 270.0))
    assert t.box == pytest.approx(
        (300 - 800 * 0.04, 270 - 760 * 0.025, 300 + 800 * 0.04, 270 + 760 * 0.025)
    )
    row = frame.image[270].astype(float)
    x = crossings(row, (response(EXPOSURE * 0.30) + response(EXPOSURE * 0.80)) / 2)
    assert x[0] == pytest.approx(t.box[0], abs=0.6) and x[-1] == pytest.approx(t.box[2], abs=0.6)


def test_distortion_moves_marks_as_the_truth_says():
    k1 = -0.25
    cam = Camera(CAM.width, CAM.height, CAM.fx, CAM.fy, CAM.cx, CAM.cy, distortion=(k1, 0, 0, 0))
    frame = render_mark("gray-squares", 2.0, pan=11.0, tilt=7.0, noise=0.0, camera=cam)
    ideal = render_mark("gray-squares", 2.0, pan=11.0, tilt=7.0, noise=0.0).truth[0]
    t = frame.truth[0]
    xn, yn = (ideal.center[0] - CX) / FX, (ideal.center[1] - CY) / FY
    r2 = xn * xn + yn * yn
    assert t.center == pytest.approx((CX + FX * xn * (1 + k1 * r2), CY + FY * yn * (1 + k1 * r2)))
    white = frame.image > response(EXPOSURE * 0.6)
    vs, us = np.nonzero(white)
    assert (us.min(), vs.min(), us.max(), vs.max()) == pytest.approx(t.box, abs=1.5)


# --- sensor ------------------------------------------------------------------------------------


def test_noise_is_deterministic_for_a_seed():
    a = render_lab("switch-3.9m", seed=5).image
    b = render_lab("switch-3.9m", seed=5).image
    c = render_lab("switch-3.9m", seed=6).image
    np.testing.assert_array_equal(a, b)
    assert np.count_nonzero(a != c) > a.size // 4
    assert np.abs(a.astype(int) - c.astype(int)).mean() < 2
    quiet = [render_lab("switch-3.9m", seed=s, noise=0.0).image for s in (1, 2)]
    np.testing.assert_array_equal(*quiet)


def _spread(profile: np.ndarray) -> tuple[int, float]:
    """Pixels off both plateaus by more than 1 % of the step, and the 10-90 % width."""
    lo, hi = profile[:5].mean(), profile[-5:].mean()
    f = (profile - lo) / (hi - lo)
    n = int(np.count_nonzero((f > 0.01) & (f < 0.99)))
    return n, float(crossings(f, 0.9)[0] - crossings(f, 0.1)[0])


@pytest.mark.parametrize("offset", [0.0, 0.25, 0.5])
def test_edges_spread_over_5_pixels_along_rows_and_3_down_columns(offset):
    # a bright panel covering the lower right quarter: a vertical and a horizontal step
    right = (offset + 0.5) / FX * 3.0 + 1.0
    z = 1.0 - (offset + 0.5) / FY * 3.0 - 1.0
    frame = render(flat_scene(0.2, ((right, z), 2.0, 2.0)), Viewpoint(), noise=0.0)
    img = frame.image.astype(float)
    n_h, w_h = _spread(img[300, 236:276])
    n_v, w_v = _spread(img[220:260, 300])
    assert n_h in (4, 5) and n_v in (2, 3)
    # Gaussian sigma 1.0 px (2.56 px) and 0.6 px (1.54 px), widened by the pixel's area
    assert 2.3 < w_h < 3.2
    assert 1.2 < w_v < 2.3
    assert w_h > 1.3 * w_v


def test_saturation_and_ten_bit_range():
    bright = render_mark("gray-squares", 1.0, illumination=3.0, noise=0.0)
    assert bright.image.dtype == np.uint8 and bright.image.max() == 255
    t8 = render_mark("gray-squares", 1.0, noise=0.0)
    t10 = render_mark("gray-squares", 1.0, noise=0.0, bits=10)
    assert t10.image.dtype == np.uint16 and t10.bits == 10
    assert 1000 < t10.image.max() <= 1023
    np.testing.assert_allclose(t10.image / 1023 * 255, t8.image, atol=0.75)
    b10 = render_mark("gray-squares", 1.0, illumination=3.0, noise=5.0, bits=10)
    assert b10.image.max() == 1023
    dark = render_mark("gray-squares", 1.0, illumination=0.02, noise=5.0)
    assert dark.image.min() == 0


def test_ten_bit_noise_is_in_ten_bit_units():
    frame = render(flat_scene(0.30), Viewpoint(), bits=10, noise=2.0)
    assert 1.8 < frame.image[200:280, 200:300].std() < 2.2


# --- light -------------------------------------------------------------------------------------


@pytest.mark.parametrize("side", ["left", "right"])
def test_directional_light_casts_the_shadow_on_the_far_side(side):
    frame = render_mark("switch-plate", 1.0, noise=0.0, light=Light(side, 0.6), wall=0.30)
    img = frame.image.astype(int)
    u, v = frame.truth[0].center
    row = int(round(v + 0.035 * FY))  # below the toggle
    edge = 0.035 * FX  # plate half width, pixels
    beside = 0.038 * FX  # 3 mm beside the plate, inside its shadow
    left, right = img[row, round(u - beside)], img[row, round(u + beside)]
    rim_l = img[row, round(u - edge + 0.002 * FX)]
    rim_r = img[row, round(u + edge - 0.002 * FX)]
    wall = response(EXPOSURE * 0.30)
    shadowed, lit = (right, left) if side == "left" else (left, right)
    assert shadowed < lit - 20
    assert abs(lit - wall) < 3
    assert (rim_l > rim_r + 10) if side == "left" else (rim_r > rim_l + 10)
    plain = render_mark("switch-plate", 1.0, noise=0.0, wall=0.30).image.astype(int)
    assert abs(plain[row, round(u - beside)] - plain[row, round(u + beside)]) <= 1


def test_wall_gradient_lights_the_wall_and_its_marks():
    wall = Wall((3.0, 0.0, 1.0), 180.0, 8.0, 4.0, 0.30, texture=0.0, gradient=0.2)
    marks = (
        MarkInstance("gray-squares", (3.0, 0.5, 1.0), 180.0),
        MarkInstance("gray-squares", (3.0, -0.5, 1.0), 180.0),
    )
    frame = render(Scene((wall,), marks, floor=None), Viewpoint(), noise=0.0)
    img = frame.image.astype(float)
    assert img[240, 500] > img[240, 10] + 5  # brighter to the right
    (lu, lv), (ru, rv) = (t.center for t in frame.truth)
    off = 0.0635 * FY / 3.0
    assert img[round(rv - off), round(ru)] > img[round(lv - off), round(lu)] + 5


# --- ground truth ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("roll", "targets"),
    [
        (0.0, ("gray-squares-a", "gray-squares-b")),
        (15.0, ("gray-squares-a", "gray-squares-b")),
        (-90.0, ("gray-squares-c",)),
        (-75.0, ("gray-squares-c",)),
        (45.0, ()),
        (90.0, ()),
    ],
)
def test_truth_lists_the_features_matching_the_roll(roll, targets):
    t = render_mark("gray-squares", 2.0, roll=roll).truth[0]
    assert t.targets == targets


def test_rolled_pattern_reads_q3_then_q1_along_its_top_row():
    frame = render_mark("gray-squares", 1.0, roll=-90.0, noise=0.0)
    (c,) = frame.truth[0].features  # Q1, with Q3 on its left
    row = frame.image[round((c.box[1] + c.box[3]) / 2)].astype(float)
    q3, q1 = response(EXPOSURE * 0.50), response(EXPOSURE * 0.08)
    width = c.box[2] - c.box[0]
    left = row[round(c.box[0] - 0.5 * width)]
    right = row[round(c.box[0] + 0.5 * width)]
    assert abs(left - q3) < 2 and abs(right - q1) < 2


def test_truth_drops_features_not_wholly_in_view():
    # pan right until the mark's centre is 10 px from the left edge: only part of it is in view
    pan = -math.degrees(math.atan((CX - 10) / FX))
    t = render_mark("gray-squares", 2.0, pan=pan).truth[0]
    assert t.center[0] == pytest.approx(10.0, abs=1e-6)
    assert t.targets == ("gray-squares-b",) and t.box[0] == 0.0  # Q4 alone is right of centre
    t = render_mark("gray-squares", 2.0).truth[0]
    for f in t.features:
        x0, y0, x1, y1 = f.box
        assert 0 <= x0 < f.center[0] < x1 <= CAM.width - 1 and 0 <= y0 < y1 <= CAM.height - 1
    assert render_mark("gray-squares", 2.0, pan=60.0).truth == []


def test_marks_facing_away_are_not_in_the_truth():
    scene = Scene((), (MarkInstance("outlet", (3.0, 0.0, 1.0), 0.0),), floor=None)
    assert render(scene, Viewpoint()).truth == []


# --- scenes ------------------------------------------------------------------------------------


def test_every_named_scene_renders_with_its_marks():
    from vislandmark.synth.lab import EXPECTED

    assert set(scene_names()) == set(EXPECTED)
    for name in scene_names():
        frame = render_lab(name, seed=1)
        assert frame.image.shape == (480, 512) and frame.image.dtype == np.uint8, name
        found = sorted(f.target for t in frame.truth for f in t.features)
        assert found == sorted(EXPECTED[name]), name
        assert 20 < frame.image.mean() < 250, name


def test_lab_scene_has_mapped_marks_for_localisation():
    scene, view, kwargs = lab_scene("lab")
    frame = render(scene, view, **kwargs)
    mapped = {m.id: m for m in scene.mark_map()}
    in_view = [t for t in frame.truth if t.features]
    assert len(in_view) >= 4 and len({MARKS[t.mark].name for t in in_view}) >= 4
    for t in in_view:
        m = mapped[t.id]
        assert 3.0 <= t.distance <= 5.0
        expected = math.atan2(m.y - view.y, m.x - view.x) - view.heading
        assert t.bearing == pytest.approx(expected)
        assert t.distance == pytest.approx(
            math.hypot(m.x - view.x, m.y - view.y, m.height - view.height)
        )
        assert m.target in t.targets
    bearings = sorted(t.bearing for t in in_view)
    assert bearings[-1] - bearings[0] > math.radians(15)


def test_mark_map_holds_every_mark_some_target_recognises_where_it_stands():
    lab = lab_scene("lab")[0]
    unreadable = MarkInstance("gray-squares", (1.0, 0.0, 1.2), 90.0, roll=45.0, id="tilted")
    scene = Scene(lab.walls, (*lab.marks, unreadable), lab.clutter)
    mark_map = scene.mark_map("lab", "the demo room")
    assert isinstance(mark_map, MarkMap) and (mark_map.name, mark_map.description) == (
        "lab",
        "the demo room",
    )
    assert all(isinstance(m, Mark) for m in mark_map)
    assert [m.id for m in mark_map] == [m.id for m in lab.marks]
    for placed, mapped in zip(lab.marks, mark_map, strict=True):
        assert mapped.target == placed.features()[0].target
        assert (mapped.x, mapped.y, mapped.height) == placed.centre
        assert mapped.facing == pytest.approx(math.radians(placed.facing))
    rolled = Scene(marks=(MarkInstance("gray-squares", (1.0, 0.0, 1.0), 180.0, roll=-90.0),))
    assert [m.target for m in rolled.mark_map()] == ["gray-squares-c"]


def test_a_mark_no_target_recognises_at_its_roll_is_left_out_of_the_map():
    scene = Scene(
        marks=(
            MarkInstance("outlet", (2.0, 1.0, 0.4), 180.0, id="o"),
            MarkInstance("outlet", (2.0, 0.0, 0.4), 180.0, roll=90.0, id="sideways"),
        )
    )
    (mark,) = scene.mark_map()
    assert (mark.id, mark.target) == ("o", "outlet")
    assert (mark.x, mark.y, mark.height, mark.facing) == (2.0, 1.0, 0.4, math.pi)
    with pytest.raises(AttributeError, match="no_such_name"):
        synth.no_such_name  # noqa: B018


def test_scene_conditions_follow_the_thesis():
    assert lab_scene("appD.1")[2] == {"illumination": 0.35}
    assert lab_scene("outlet-3.5m-bright")[2] == {"illumination": 1.4}
    assert lab_scene("switch-3.9m-light-right")[2]["light"] == Light("right", 0.9)
    for name, distance in [
        ("fig6.2", 5.5),
        ("fig6.3", 1.0),
        ("fig6.3-side", 1.0),
        ("outlet-5.3m", 5.3),
        ("switch-2.3m", 2.3),
        ("machine-3.6m", 3.6),
    ]:
        t = render_lab(name).truth
        assert min(
            abs(x.depth if name != "fig6.3-side" else x.distance) for x in t
        ) == pytest.approx(distance, abs=0.02), name
    side = render_lab("fig6.3-side").truth[0]
    assert abs(side.corners[1][1] - side.corners[0][1]) > 2  # seen obliquely


def test_lab_frame_renders_fast():
    scene, view, kwargs = lab_scene("lab")
    render(scene, view, **kwargs)
    best = min(_timed(lambda: render(scene, view, **kwargs)) for _ in range(3))
    assert best < 0.1


def _timed(fn) -> float:
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


def test_mark_texture_is_the_model():
    tex = mark_texture("wang-two-bar", 1000.0)
    assert tex.shape == (178, 127) and tex.dtype == np.float32
    assert tex[89, 63] == pytest.approx(0.85, rel=1e-6) and tex[89, 40] == pytest.approx(
        0.08, rel=1e-6
    )
    lit = mark_texture("switch-plate", 1000.0, light=(-0.6, 0.0))
    assert lit[57, 1] > lit[57, 68]
    for model in MARKS.values():
        for f in model.features:
            x0, y0, x1, y1 = f.region
            assert -model.width / 2 - 1e-9 <= x0 < x1 <= model.width / 2 + 1e-9
            assert -model.height / 2 - 1e-9 <= y0 < y1 <= model.height / 2 + 1e-9


# --- arguments ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("call", "error", "match"),
    [
        (lambda: render_mark("nope", 1.0), ValueError, "`mark`"),
        (lambda: render_mark("outlet", 0.0), ValueError, "`distance`"),
        (lambda: render_mark("outlet", 2.0, slant=95.0), ValueError, "`slant`"),
        (lambda: render_mark("outlet", 2.0, bits=12), ValueError, "`bits`"),
        (lambda: render_mark("outlet", 2.0, illumination=-1.0), ValueError, "`illumination`"),
        (lambda: render_mark("outlet", 2.0, noise=-1.0), ValueError, "`noise`"),
        (lambda: render_mark("outlet", 2.0, seed=-1), ValueError, "`seed`"),
        (lambda: render_mark("outlet", 2.0, seed=1.5), TypeError, "`seed`"),
        (lambda: render(Scene(), "view"), TypeError, "`view`"),
        (lambda: render(Scene(), Viewpoint(), light="left"), TypeError, "`light`"),
        (lambda: Light("up"), ValueError, "`side`"),
        (lambda: Light("left", 2.0), ValueError, "`strength`"),
        (lambda: MarkInstance("outlet", (1.0, 2.0), 0.0), ValueError, "`centre`"),
        (lambda: MarkInstance("outlet", (1.0, 2.0, 3.0), "north"), TypeError, "`facing`"),
        (lambda: Wall((0.0, 0.0, 1.0), 0.0, 0.0, 3.0), ValueError, "`width`"),
        (lambda: Clutter("sofa", (0.0, 0.0, 1.0), 0.0, 1.0, 1.0), ValueError, "`kind`"),
        (
            lambda: Scene(
                marks=(
                    MarkInstance("outlet", (1, 0, 1), 0, id="a"),
                    MarkInstance("outlet", (2, 0, 1), 0, id="a"),
                )
            ),
            ValueError,
            "ids",
        ),
        (lambda: Scene(walls=("wall",)), TypeError, "`walls`"),
        (lambda: Viewpoint(camera="thesis"), TypeError, "`camera`"),
        (lambda: lab_scene("fig9.9"), ValueError, "`name`"),
        (lambda: mark_texture("outlet", 1.0), ValueError, "`pixels_per_metre`"),
        (lambda: response(10.0, bits=9), ValueError, "`bits`"),
    ],
)
def test_bad_arguments_are_refused_by_name(call, error, match):
    with pytest.raises(error, match=match):
        call()


def test_motion_blur_smears_along_rows_only_and_is_off_by_default():
    from vislandmark.synth.render import motion_blur

    plain = synth.render_mark("wang-two-bar", 2.0, noise=0.0, seed=1).image
    assert np.array_equal(
        plain, synth.render_mark("wang-two-bar", 2.0, noise=0.0, blur_px=0.0).image
    )
    smeared = synth.render_mark("wang-two-bar", 2.0, noise=0.0, blur_px=8.0).image
    row = plain.shape[0] // 2
    steep = np.abs(np.diff(plain[row].astype(int))).max()
    assert np.abs(np.diff(smeared[row].astype(int))).max() <= steep / 2
    column = np.abs(np.diff(smeared[:, 256].astype(int))).max()
    assert column > np.abs(np.diff(smeared[row].astype(int))).max()
    spike = np.zeros((1, 31), np.float32)
    spike[0, 15] = 1.0
    out = motion_blur(spike, 8.0)[0]
    assert out.sum() == pytest.approx(1.0, abs=1e-6)
    assert np.count_nonzero(out) == 9 and out[11] == out[19] == pytest.approx(out[15] / 2)
    with pytest.raises(ValueError, match="blur_px"):
        synth.render_mark("outlet", 2.0, blur_px=-1.0)
