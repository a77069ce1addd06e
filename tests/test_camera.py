"""Camera model: the thesis camera, bearings (eq. A-1), projection, intrinsics files."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from vislandmark.pose import Camera

DISTORTED = dict(distortion=(-0.25, 0.08, 0.0012, -0.0008, -0.01))


def test_thesis_camera_field_of_view():
    cam = Camera.thesis()
    assert (cam.width, cam.height) == (512, 480)
    hfov, vfov = cam.fov
    assert math.degrees(hfov) == pytest.approx(30.8, abs=1e-9)
    assert math.degrees(vfov) == pytest.approx(23.3, abs=1e-9)
    assert cam.fx == pytest.approx(256 / math.tan(math.radians(15.4)))
    assert cam.fy == pytest.approx(240 / math.tan(math.radians(11.65)))
    assert cam.fx != pytest.approx(cam.fy, rel=0.05)
    # The image edge is half the field of view away from the axis.
    assert math.degrees(cam.bearing(-0.5, 100)) == pytest.approx(15.4, abs=1e-9)
    assert math.degrees(cam.bearing(511.5, 100)) == pytest.approx(-15.4, abs=1e-9)


def test_bearing_sign_left_is_positive():
    cam = Camera.thesis()
    assert cam.bearing(cam.cx, cam.cy) == 0.0
    assert cam.bearing(cam.cx - 50, cam.cy) > 0
    assert cam.bearing(cam.cx + 50, cam.cy) < 0
    # A point to the left of the vehicle projects left of the centre and has positive bearing.
    u, v = cam.project([[4.0, 0.5, 0.0]])[0]
    assert u < cam.cx
    assert cam.bearing(u, v) == pytest.approx(math.atan2(0.5, 4.0), abs=1e-12)


def test_bearing_is_eq_a1_without_tilt_or_distortion():
    cam = Camera(640, 480, 610.0, 640.0, 319.5, 239.5, pan=0.25)
    rng = np.random.default_rng(1)
    u = rng.uniform(0, 640, 50)
    v = rng.uniform(0, 480, 50)
    expected = np.arctan2(-(u - cam.cx), cam.fx) + cam.pan
    assert np.array_equal(cam.bearings(u, v), expected)
    assert cam.bearing(float(u[0]), float(v[0])) == expected[0]


def test_bearings_vectorised_shape():
    cam = Camera.thesis(tilt=0.1)
    u = np.full((3, 4), 100.0)
    v = np.full((3, 4), 50.0)
    assert cam.bearings(u, v).shape == (3, 4)
    with pytest.raises(ValueError, match="same shape"):
        cam.bearings(np.zeros(3), np.zeros(4))
    with pytest.raises(ValueError, match="finite"):
        cam.bearings([np.nan], [1.0])


@pytest.mark.parametrize("tilt_deg", [-20.0, 0.0, 12.0])
@pytest.mark.parametrize("pan_deg", [0.0, 35.0])
@pytest.mark.parametrize("distortion", [None, DISTORTED["distortion"]])
def test_project_then_bearing_round_trip(tilt_deg, pan_deg, distortion):
    cam = Camera(
        640,
        480,
        520.0,
        530.0,
        322.0,
        236.0,
        distortion,
        math.radians(pan_deg),
        math.radians(tilt_deg),
    )
    rng = np.random.default_rng(7)
    # Points in front of the camera, spread over most of the image.
    rays = cam.rays(rng.uniform(20, 620, 200), rng.uniform(20, 460, 200))
    ranges = rng.uniform(1.0, 8.0, 200)
    height = 0.6
    points = rays * ranges[:, None] + np.array([0.0, 0.0, height])
    uv = cam.project(points, height=height)
    assert np.all(np.isfinite(uv))
    again = cam.project(cam.rays(uv[:, 0], uv[:, 1]) * 3.0 + [0, 0, height], height=height)
    np.testing.assert_allclose(again, uv, atol=1e-6)
    bearings = cam.bearings(uv[:, 0], uv[:, 1])
    expected = np.arctan2(points[:, 1], points[:, 0])
    np.testing.assert_allclose(np.angle(np.exp(1j * (bearings - expected))), 0, atol=1e-9)


def test_tilt_changes_rows_not_bearing_of_centre_column():
    level = Camera.thesis()
    up = Camera.thesis(tilt=math.radians(10))
    point = [[5.0, 0.0, 0.8]]
    v_level = level.project(point)[0, 1]
    v_up = up.project(point)[0, 1]
    assert v_up > v_level  # tilting up moves the scene down in the image
    assert up.bearing(up.cx, 10.0) == pytest.approx(0.0, abs=1e-15)
    # Off-axis, tilt bends the horizontal angle of a column: eq. A-1 no longer holds exactly.
    u, v = up.project([[5.0, 1.0, 1.5]])[0]
    assert up.bearing(u, v) == pytest.approx(math.atan2(1.0, 5.0), abs=1e-12)
    assert abs(math.atan2(-(u - up.cx), up.fx) - math.atan2(1.0, 5.0)) > 1e-3


def test_points_behind_camera_project_to_nan():
    cam = Camera.thesis()
    uv = cam.project([[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [2.0, 0.0, 0.0]])
    assert np.all(np.isnan(uv[:2]))
    np.testing.assert_allclose(uv[2], [cam.cx, cam.cy])
    with pytest.raises(ValueError, match="points_vehicle"):
        cam.project([1.0, 2.0])


def test_distortion_moves_corners_and_undistortion_recovers_them():
    ideal = Camera(640, 480, 500.0, 500.0, 320.0, 240.0)
    lens = Camera(640, 480, 500.0, 500.0, 320.0, 240.0, **DISTORTED)
    point = [[3.0, 1.6, -1.0]]
    assert np.linalg.norm(lens.project(point) - ideal.project(point)) > 5.0
    u, v = lens.project(point)[0]
    assert lens.bearing(u, v) == pytest.approx(math.atan2(1.6, 3.0), abs=1e-10)
    assert abs(ideal.bearing(u, v) - math.atan2(1.6, 3.0)) > 1e-3


@pytest.mark.parametrize(
    "kwargs, exc, match",
    [
        (dict(width=0), ValueError, "width"),
        (dict(height=2.5), TypeError, "height"),
        (dict(fx=-1.0), ValueError, "fx"),
        (dict(fy=0.0), ValueError, "fy"),
        (dict(cx=math.inf), ValueError, "cx"),
        (dict(cy="a"), TypeError, "cy"),
        (dict(distortion=(0.1, 0.2, 0.3)), ValueError, "distortion"),
        (dict(distortion=(0.1, math.nan, 0, 0)), ValueError, "distortion"),
        (dict(distortion="abcd"), TypeError, "distortion"),
        (dict(tilt=math.radians(95)), ValueError, "tilt"),
        (dict(pan=math.nan), ValueError, "pan"),
    ],
)
def test_constructor_validation(kwargs, exc, match):
    args = dict(width=640, height=480, fx=500.0, fy=500.0, cx=320.0, cy=240.0)
    args.update(kwargs)
    with pytest.raises(exc, match=match):
        Camera(**args)


def test_zero_distortion_is_none():
    assert Camera(64, 48, 50.0, 50.0, 32.0, 24.0, distortion=[0, 0, 0, 0]).distortion is None
    assert Camera(64, 48, 50.0, 50.0, 32.0, 24.0, distortion=[0.1, 0, 0, 0]).distortion == (
        0.1,
        0.0,
        0.0,
        0.0,
    )


def test_save_load_round_trip(tmp_path):
    cam = Camera(
        640,
        512,
        533.1,
        532.7,
        341.2,
        235.9,
        DISTORTED["distortion"],
        math.radians(12.5),
        math.radians(-4.0),
        name="left",
        description="chessboard calibration",
        rms=0.31,
    )
    path = tmp_path / "cam.yaml"
    cam.save(path)
    back = Camera.load(path)
    for key in ("width", "height", "fx", "fy", "cx", "cy", "distortion", "name", "description"):
        assert getattr(back, key) == getattr(cam, key), key
    assert back.rms == cam.rms
    assert back.pan == pytest.approx(cam.pan, abs=1e-15)
    assert back.tilt == pytest.approx(cam.tilt, abs=1e-15)
    thesis = Camera.thesis()
    thesis.save(path)
    assert Camera.load(path) == thesis


def test_load_minimal_file_uses_defaults(tmp_path):
    path = tmp_path / "cam.yaml"
    path.write_text("width: 320\nheight: 240\nfx: 300\nfy: 300\ncx: 160\ncy: 120\ndistortion: []\n")
    cam = Camera.load(path)
    assert (cam.pan, cam.tilt, cam.distortion, cam.rms, cam.name) == (0.0, 0.0, None, None, "")
    path.write_text(path.read_text() + "pan: 90\ntilt: -10\n")
    cam = Camera.load(path)
    assert cam.pan == pytest.approx(math.pi / 2)
    assert cam.tilt == pytest.approx(math.radians(-10))


GOOD = "width: 320\nheight: 240\nfx: 300.0\nfy: 310.0\ncx: 160\ncy: 120\ndistortion: [0, 0, 0, 0]\n"


@pytest.mark.parametrize(
    "change, match",
    [
        ("focal: 3\n", r"unknown key `focal`"),
        ("rms: -1\n", r"key `rms` must be zero or positive"),
        ("rms: abc\n", r"key `rms` must be a finite number"),
        ("pan: [1]\n", r"key `pan` must be a finite number"),
        ("tilt: 120\n", r"key `tilt` must be within"),
        ("name: 5\n", r"key `name` must be a string"),
        ("description: [a]\n", r"key `description` must be a string"),
    ],
)
def test_load_errors_extra_keys(tmp_path, change, match):
    path = tmp_path / "cam.yaml"
    path.write_text(GOOD + change)
    with pytest.raises(ValueError, match=f"cam.yaml: {match}"):
        Camera.load(path)


@pytest.mark.parametrize(
    "key, value, match",
    [
        ("width", "0", r"key `width` must be a positive integer"),
        ("height", "240.5", r"key `height` must be a positive integer"),
        ("width", "true", r"key `width` must be a positive integer"),
        ("fx", "-300", r"key `fx` must be positive"),
        ("fy", "'310'", r"key `fy` must be a finite number"),
        ("cx", ".nan", r"key `cx` must be a finite number"),
        ("cy", "null", r"key `cy` must be a finite number"),
        ("distortion", "0.1", r"key `distortion` must be a list"),
        ("distortion", "[0.1, 0.2, 0.3]", r"key `distortion` must have 4, 5, 8, 12 or 14"),
        ("distortion", "[0.1, x, 0, 0]", r"key `distortion\[1\]` must be a finite number"),
    ],
)
def test_load_errors_bad_values(tmp_path, key, value, match):
    lines = [f"{key}: {value}" if ln.startswith(f"{key}:") else ln for ln in GOOD.splitlines()]
    path = tmp_path / "cam.yaml"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match=f"cam.yaml: {match}"):
        Camera.load(path)


@pytest.mark.parametrize("key", ["width", "height", "fx", "fy", "cx", "cy", "distortion"])
def test_load_errors_missing_key(tmp_path, key):
    lines = [ln for ln in GOOD.splitlines() if not ln.startswith(f"{key}:")]
    path = tmp_path / "cam.yaml"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match=f"cam.yaml: missing key `{key}`"):
        Camera.load(path)


def test_load_errors_file(tmp_path):
    with pytest.raises(ValueError, match="no such file"):
        Camera.load(tmp_path / "missing.yaml")
    path = tmp_path / "list.yaml"
    path.write_text("- 1\n- 2\n")
    with pytest.raises(ValueError, match="list.yaml: expected a mapping"):
        Camera.load(path)


def test_a_camera_file_that_cannot_be_written_is_one_line_naming_it(tmp_path):
    import pytest

    from vislandmark.pose import Camera

    with pytest.raises(ValueError, match=r"no-such-folder/cam.yaml: cannot be written \("):
        Camera.thesis().save(tmp_path / "no-such-folder" / "cam.yaml")
    with pytest.raises(ValueError, match="cannot be written"):
        Camera.thesis().save(tmp_path)


def test_mount_height_round_trips_and_refuses_a_bad_value(tmp_path):
    cam = dataclasses.replace(Camera.thesis(), mount_height=0.95)
    cam.save(tmp_path / "c.yaml")
    assert Camera.load(tmp_path / "c.yaml").mount_height == 0.95
    assert cam.scaled(1024, 960).mount_height == 0.95
    (tmp_path / "bad.yaml").write_text(
        (tmp_path / "c.yaml").read_text().replace("mount_height: 0.95", "mount_height: -1")
    )
    with pytest.raises(ValueError, match=r"bad.yaml: key `mount_height` must be zero or positive"):
        Camera.load(tmp_path / "bad.yaml")


@pytest.mark.parametrize("tilt_deg", [-7.0, 0.0, 5.0])
def test_elevation_of_a_projected_point_is_its_angle_above_the_camera(tilt_deg):
    cam = dataclasses.replace(Camera.thesis(), tilt=math.radians(tilt_deg), mount_height=1.0)
    # points 2.5-4 m ahead, left and right, 0.3 m below to 0.4 m above the optical centre
    pts = np.array([[2.5, 0.3, 1.4], [4.0, -0.5, 0.7], [3.0, 0.0, 1.0]])
    uv = cam.project(pts, height=1.0)
    want = np.arctan2(pts[:, 2] - 1.0, np.hypot(pts[:, 0], pts[:, 1]))
    np.testing.assert_allclose(cam.elevations(uv[:, 0], uv[:, 1]), want, atol=1e-9)
