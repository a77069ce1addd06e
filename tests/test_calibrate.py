"""Photometric (thesis §6.3, §4.1, §7.1.1) and geometric calibration."""

import cv2
import numpy as np
import pytest
from conftest import DATA

import vislandmark as vl
from vislandmark import calibration as cal
from vislandmark import synth
from vislandmark.synth import EXPOSURE, Clutter, Scene, Viewpoint, Wall

APERTURES = cal.THESIS_APERTURES
PANELS = (0.85, 0.42, 0.21, 0.10)
TOP_BRIGHTNESS = 235.0
"""Object brightness O of the whitest panel at aperture 1.4: reading 250, approaching 255."""
ILLUMINATION = TOP_BRIGHTNESS / (EXPOSURE * PANELS[0])


def panel_scene(*, gradient: float = 0.0, texture: float = 0.0) -> Scene:
    """Four flat gray panels (one stop apart) on a mid-gray wall 2 m ahead of the camera."""
    places = [(0.25, 1.12), (-0.25, 1.12), (0.25, 0.88), (-0.25, 0.88)]
    panels = tuple(
        Clutter("panel", (2.0, y, z), 180.0, 0.16, 0.16, r) for (y, z), r in zip(places, PANELS)
    )
    wall = Wall((2.0, 0.0, 1.0), 180.0, 20.0, 6.0, 0.3, texture=texture, gradient=gradient)
    return Scene(walls=(wall,), clutter=panels, floor=None)


def aperture_series(scene: Scene, *, bits: int = 8) -> list[np.ndarray]:
    """The scene through the half-stop series: light ∝ (1.4 / index)² (eq. 4-2)."""
    view = Viewpoint(0.0, 0.0, 0.0, 1.0)
    return [
        synth.render(
            scene, view, illumination=ILLUMINATION * (1.4 / a) ** 2, bits=bits, seed=i
        ).image
        for i, a in enumerate(APERTURES)
    ]


@pytest.fixture(scope="module")
def series8():
    return aperture_series(panel_scene())


@pytest.fixture(scope="module")
def series10():
    return aperture_series(panel_scene(), bits=10)


@pytest.fixture(scope="module")
def result8(series8):
    return cal.response_from_series(series8, APERTURES)


def true_table(result, bits=8):
    """LogTable.from_response on the exact simulated response at the result's rows."""
    brightness = TOP_BRIGHTNESS * result.light / 255.0
    readings = synth.response(brightness, bits=bits)
    return vl.LogTable.from_response(readings, brightness, bits=bits)


# --- series --------------------------------------------------------------------------------


def test_series_recovers_the_simulated_response_within_3_levels(result8):
    assert result8.warnings == ()
    assert len(result8.areas) == 4
    true_offsets = np.log2(np.array([*PANELS, 0.3]) / PANELS[0])
    for area in result8.areas:
        assert np.abs(true_offsets - area.offset).min() < 0.03
    truth = true_table(result8)
    r = np.arange(10, 256)
    error = np.abs(result8.table.values[r].astype(int) - truth.values[r].astype(int))
    assert error.max() <= 3
    # and against eq. 4-3 applied to the exact response between the first and last rows
    a, b = truth.coefficients
    inside = r[(r >= result8.readings[-1]) & (r <= result8.readings[0])]
    exact = a * np.log10(synth.inverse_response(inside.astype(float))) + b
    assert np.abs(result8.table.values[inside] - exact).max() <= 3
    assert result8.table.values[:10].tolist() == list(range(10))
    assert result8.disagreement_levels < 1.5


def test_rows_are_half_stops_down_to_the_dimmest_reading(result8):
    steps = np.diff(np.log2(result8.light))
    assert np.allclose(steps[:-1], -0.5)
    assert -0.55 <= steps[-1] < 0
    assert result8.readings[-1] == pytest.approx(10.0, abs=0.02)
    assert result8.light[0] == 255.0
    assert np.all(np.diff(result8.readings) < 0)


def test_given_areas_give_the_same_table(series8, result8):
    areas = [a.area for a in result8.areas]
    again = cal.response_from_series(series8, APERTURES, areas)
    assert np.array_equal(again.table.values, result8.table.values)
    one = cal.response_from_series(series8, APERTURES, areas[:1])
    assert np.abs(one.table.values.astype(int) - result8.table.values).max() <= 2


def test_flat_areas_are_the_panels_brightest_first(series8):
    areas = cal.find_flat_areas(series8[0])
    means = [series8[0][y0:y1, x0:x1].mean() for x0, y0, x1, y1 in areas]
    assert len(areas) == 4 and means == sorted(means, reverse=True)
    assert 245 < means[0] < 254


def test_a_wrong_aperture_setting_is_reported(series8, result8):
    areas = [a.area for a in result8.areas]
    apertures = list(APERTURES)
    apertures[5] = 3.7  # the lens was at 3.4
    out = cal.response_from_series(series8, apertures, areas)
    assert any("(aperture 3.7)" in w and "off the smooth curve" in w for w in out.warnings)
    assert any("disagree" in w for w in out.warnings)


def test_save_and_load_round_trip(result8, tmp_path):
    path = tmp_path / "camera.yaml"
    result8.save(path)
    table = vl.LogTable.load(path)
    assert np.array_equal(table.values, result8.table.values)
    assert table.coefficients == pytest.approx(result8.table.coefficients, abs=1e-4)
    assert "eq. 4-3" in path.read_text()


# --- written tables -------------------------------------------------------------------------


def test_table_4_1_gives_the_thesis_constants_and_appendix_c(appendix_c):
    result = cal.response_from_table(DATA / "table_4_1.csv")
    a, b = result.table.coefficients
    assert a == pytest.approx(148.0, abs=0.05) and b == pytest.approx(-101.1, abs=0.05)
    diffs = [abs(int(result.table.values[r]) - c) for r, c in appendix_c.items() if r >= 10]
    assert len(diffs) == 238 and max(diffs) <= 4
    assert result.light[0] == 255.0 and result.table.name == "table_4_1"


@pytest.mark.parametrize("brightness, a", [("aperture", 147.3), ("column", 150.5)])
def test_table_4_1_other_brightness_columns(brightness, a):
    result = cal.response_from_table(DATA / "table_4_1.csv", brightness=brightness)
    assert result.table.coefficients[0] == pytest.approx(a, abs=0.1)


@pytest.mark.parametrize(
    "text, match",
    [
        ("aperture_index,reading\n1.4,255\n2,200\n2.8,150\n", "missing column 'brightness_readi"),
        ("aperture_index,brightness_reading\n1.4,255\n2,x\n2.8,150\n", "line 4 .*not a number"),
        ("aperture_index,brightness_reading\n1.4,255\n2,200\n", "2 rows; .* at least 3"),
        ("aperture_index,brightness_reading\n1.4,255\n2,200\n2,150\n", "2 is given at posit"),
        ("aperture_index,brightness_reading\n1.4,255\n2,100\n2.8,150\n", "must be monotone"),
    ],
)
def test_bad_tables_are_refused_with_the_file_name(tmp_path, text, match):
    path = tmp_path / "bad.csv"
    path.write_text("# comment\n" + text)
    with pytest.raises(ValueError, match=f"bad.csv: .*{match}"):
        cal.response_from_table(path)


# --- Debevec cross-check --------------------------------------------------------------------


def test_debevec_agrees_within_one_reading_step_and_1_5_levels():
    """OpenCV's per-pixel method against our per-area one on a wall with a light gradient.

    Tolerance: Debevec solves g at integer readings from integer pixels, so it cannot place a
    reading better than the light one reading step spans, ``step(z)`` log levels — 3.2 at reading
    9 (Table 4.1: 9 -> 16 over half a stop), under 1.7 above 20; our own rows lie within 1.5
    levels of the exact response between half-stop rows. Hence |ours − Debevec| <= step(z) + 1.5.
    """
    images = aperture_series(panel_scene(gradient=0.8, texture=0.05))
    result = cal.response_from_series(images, APERTURES)
    comparison = cal.compare_with_debevec(images, APERTURES, result, samples=250)
    z = comparison.readings
    values = result.table.values.astype(float)
    step = (values[np.minimum(z + 1, 255)] - values[z - 1]) / 2
    assert z[0] == 10 and z.size > 200
    assert np.all(np.abs(comparison.difference_levels) <= step + 1.5)
    assert comparison.max_difference < 3.5
    assert comparison.ours[z == comparison.reference] == 0.0


# --- 10-bit grabber (§7.1.1) ----------------------------------------------------------------


def test_ten_bit_series_gives_a_1024_entry_table(series10, result8):
    result = cal.response_from_series(series10, APERTURES, bits=10)
    assert result.table.bits == 10 and result.table.values.shape == (1024,)
    truth = true_table(result, bits=10)
    r = np.arange(40, 1024)
    assert np.abs(result.table.values[r].astype(int) - truth.values[r]).max() <= 3
    assert np.abs(result.table.values[::4][11:].astype(int) - result8.table.values[11:]).max() <= 3


def test_ten_bit_frames_give_the_same_detections_and_finer_dark_levels(series10, result8):
    table10 = cal.response_from_series(series10, APERTURES, bits=10).table
    target = vl.builtin_target("outlet")
    found = {}
    for bits, table in ((8, result8.table), (10, table10)):
        frame = synth.render_mark("outlet", 1.5, illumination=0.35, bits=bits, seed=3)
        found[bits] = vl.Recognizer([target], table=table).recognize(frame.image).detections
    assert [d.target for d in found[8]] == [d.target for d in found[10]] == ["outlet"]
    assert np.hypot(*np.subtract(found[8][0].center, found[10][0].center)) <= 1.0

    # §7.1.1: a dim wall (readings 8..32 in 8-bit) seen through both grabbers, without noise
    dim = Scene(walls=(Wall((2.0, 0.0, 1.0), 180.0, 20.0, 6.0, 0.3, 0.0, gradient=0.8),))
    view = Viewpoint(0.0, 0.0, 0.0, 1.0)
    levels, jumps = {}, {}
    for bits, table in ((8, result8.table), (10, table10)):
        image = synth.render(dim, view, illumination=0.1, noise=0.0, bits=bits).image
        usable = np.unique(table.apply(image)[240])
        usable = usable[usable >= table.floor].astype(int)
        levels[bits], jumps[bits] = usable.size, np.diff(usable).max()
    assert levels[10] >= 1.8 * levels[8]
    assert jumps[10] * 2 <= jumps[8]


# --- errors ---------------------------------------------------------------------------------


def flat_frames(brightness=(200.0, 60.0), apertures=APERTURES[:6], top=1.0):
    """Frames of two flat halves, left and right, through the simulated response."""
    frames = []
    for a in apertures:
        light = top * (1.4 / a) ** 2
        row = np.repeat(np.array(brightness) * light, 16)
        frames.append(np.rint(synth.response(np.tile(row, (16, 1)))).astype(np.uint8))
    return frames


AREAS = [(2, 2, 14, 14), (18, 2, 30, 14)]


def test_flat_frames_work():
    result = cal.response_from_series(flat_frames(), APERTURES[:6], AREAS)
    assert result.table.bits == 8 and len(result.areas) == 2


@pytest.mark.parametrize(
    "images, apertures, areas, match",
    [
        (flat_frames()[:2], APERTURES[:2], AREAS, "has 2 images; a series needs at least 3"),
        (flat_frames(), APERTURES[:5], AREAS, "`apertures` has 5 values for 6 images"),
        (flat_frames(), (1.4, 1.7, 0, 2.4, 2.8, 3.4), AREAS, "positive .* got 0 at position 2"),
        (flat_frames(), (1.4, 1.7, 2, 2, 2.8, 3.4), AREAS, "distinct: 2 is given at positions"),
        (
            flat_frames(),
            APERTURES[:6],
            [(5, 5, 5, 9)],
            r"`areas\[0\]` = \(5, 5, 5, 9\) has no pixels .* in image 0 \(\d+ x \d+\)",
        ),
        (
            flat_frames(),
            APERTURES[:6],
            [(2, 2, 14, 14), (30, 2, 40, 9)],
            r"`areas\[1\]` = \(30, 2, 40, 9\) reaches outside image 0 \(\d+ x \d+\); need 0 <= x0",
        ),
        (
            flat_frames(top=1.3),
            APERTURES[:6],
            AREAS,
            r"area 0 \(2, 2, 14, 14\) is saturated in image 0 \(aperture 1.4\)",
        ),
        (
            flat_frames(),
            (1.4, 1.7, 2.4, 2, 2.8, 3.4),
            AREAS,
            r"area 0 .* not monotone: .* in image 3 \(aperture 2\) does not rise above .* in "
            r"image 2 \(aperture 2.4\)",
        ),
    ],
)
def test_series_errors_name_the_argument_area_and_image(images, apertures, areas, match):
    with pytest.raises(ValueError, match=match):
        cal.response_from_series(images, apertures, areas)


def test_an_area_that_is_not_four_integers_is_named():
    with pytest.raises(TypeError, match=r"`areas\[0\]` must be four integers"):
        cal.response_from_series(flat_frames(), APERTURES[:6], [(2, 2, 14)])


def test_load_images_reads_with_read_image_and_warns(tmp_path):
    paths = [tmp_path / "eight.png", tmp_path / "ten.png"]
    cv2.imwrite(str(paths[0]), np.full((8, 8), 200, np.uint8))
    cv2.imwrite(str(paths[1]), np.full((8, 8), 800, np.uint16))
    with pytest.warns(DeprecationWarning, match="vislandmark.sources.read_image"):
        (image,) = cal.load_images(paths[:1])
    assert np.array_equal(image, vl.sources.read_image(paths[0]))
    with pytest.warns(DeprecationWarning), pytest.raises(ValueError, match=r"ten\.png: uint16"):
        cal.load_images(paths)
    with pytest.warns(DeprecationWarning):
        assert int(cal.load_images(paths[1:], bits=10)[0].max()) == 800


def test_series_refuses_the_wrong_depth():
    with pytest.raises(TypeError, match="image 0.* dtype uint16, got uint8"):
        cal.response_from_series(flat_frames(), APERTURES[:6], AREAS, bits=10)


# --- intrinsics -----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def chessboard():
    names = [f"left0{i}.jpg" for i in range(1, 9)]
    images = [cv2.imread(str(DATA / n), cv2.IMREAD_GRAYSCALE) for n in names]
    return names, images, [cal.find_board(im) for im in images]


def test_intrinsics_from_the_chessboard_photographs(chessboard, tmp_path):
    names, images, _ = chessboard
    result = cal.calibrate_intrinsics(images, (9, 6), 0.025, names=names)
    cam = result.camera
    assert (cam.width, cam.height) == (640, 512)
    assert result.rms < 0.5 and result.rejected == () and len(result.errors) == 8
    assert max(result.errors.values()) < 0.5
    assert cam.fx == pytest.approx(cam.fy, rel=0.01)
    assert abs(cam.cx - 319.5) < 20 and abs(cam.cy - 255.5) < 20
    path = tmp_path / "camera.yaml"
    result.save(path)
    back = vl.Camera.load(path)
    assert (back.fx, back.fy, back.cx, back.cy, back.rms) == (
        cam.fx,
        cam.fy,
        cam.cx,
        cam.cy,
        cam.rms,
    )
    assert back.distortion == cam.distortion


def test_focal_length_is_stable_leaving_any_photo_out(chessboard):
    names, _, corners = chessboard
    full = cal.calibrate_from_corners(corners, (640, 512), names=names).camera.fx
    for k in range(len(corners)):
        rest = [c for i, c in enumerate(corners) if i != k]
        fx = cal.calibrate_from_corners(rest, (640, 512)).camera.fx
        assert fx == pytest.approx(full, rel=0.02), names[k]


def test_photos_without_the_board_are_reported(chessboard):
    names, images, _ = chessboard
    blank = np.full_like(images[0], 128)
    result = cal.calibrate_intrinsics([blank, *images[:4]], names=["blank.png", *names[:4]])
    assert result.rejected == ("blank.png",) and len(result.used) == 4
    with pytest.raises(ValueError, match=r"found in 2 of 4 images \(not found in a, b\)"):
        cal.calibrate_intrinsics([blank, blank, *images[:2]], names=["a", "b", "c", "d"])
    with pytest.raises(ValueError, match="`images` has 2 images; at least 3"):
        cal.calibrate_intrinsics(images[:2])
    with pytest.raises(ValueError, match="d: 320 x 256 pixels, the first image is 640 x 512"):
        small = cv2.resize(images[0], (320, 256))
        cal.calibrate_intrinsics([*images[:3], small], names=["a", "b", "c", "d"])


def test_calibration_exports_every_name_of_its_all():
    for name in cal.__all__:
        assert getattr(cal, name) is not None, name
    assert cal.compare_with_debevec.__module__ == "vislandmark.calibration.debevec"
