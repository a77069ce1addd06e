"""Hardening: nothing a user can feed the library crashes it, hangs it or answers wrongly.

Arrays of every wrong kind through the public functions, hand-edited files of every wrong kind
through the loaders, and properties of the recognizer over arbitrary frames (hypothesis).
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
from drawing import TABLE_4_1_LOG_O, TABLE_4_1_READINGS, draw
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import vislandmark as vl
from vislandmark import _resources, teach, viz
from vislandmark import sources as capture
from vislandmark._validate import MAX_PIXELS
from vislandmark._yamlfile import MAX_DEPTH, MAX_NODES, read_yaml_mapping
from vislandmark.pose import Camera, MarkMap
from vislandmark.targets import Geometry, TargetFileError

DATA = Path(__file__).parent / "data"
TARGETS = Path(_resources.data_dir("targets"))
FAST = settings(
    max_examples=25,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)


@pytest.fixture(scope="module")
def recognizer():
    return vl.Recognizer(vl.builtin_targets())


@pytest.fixture(scope="module")
def lab():
    return vl.synth.render_lab("lab").image


# ---------------------------------------------------------------------------------------------
# Arrays through the public functions

FRAME_USERS = {
    "recognize": lambda f: vl.Recognizer([vl.builtin_target("outlet")]).recognize(f),
    "apply": lambda f: vl.LogTable.thesis().apply(f),
    "extract_edges": lambda f: vl.extract_edges(f),
    "analyse_line": lambda f: viz.analyse_line(f, 0),
    "teach_target": lambda f: teach.teach_target(f, (0, 0, 9, 9), "x"),
    "dim_frame": lambda f: teach.dim_frame(f, vl.LogTable.thesis(), 0.5),
    "scaled_frame": lambda f: teach.scaled_frame(f, 0.5),
    "fit_frame": lambda f: capture.fit_frame(f, (512, 480)),
}
BAD_FRAMES = {
    "float": (lambda: np.zeros((20, 20)), TypeError, "dtype"),
    "NaN": (lambda: np.full((20, 20), np.nan), TypeError, "dtype"),
    "int32": (lambda: np.zeros((20, 20), np.int32), TypeError, "dtype"),
    "bool": (lambda: np.zeros((20, 20), bool), TypeError, "dtype"),
    "list": (lambda: [[0, 1], [2, 3]], TypeError, "NumPy array"),
    "None": (lambda: None, TypeError, "NumPy array"),
    "empty": (lambda: np.zeros((0, 20), np.uint8), ValueError, "empty"),
    "1-D": (lambda: np.zeros(20, np.uint8), ValueError, "2-dimensional"),
    "huge": (lambda: np.broadcast_to(np.uint8(0), (9000, 9000)), ValueError, "at most"),
}


@pytest.mark.parametrize("bad", sorted(BAD_FRAMES))
@pytest.mark.parametrize("user", sorted(FRAME_USERS))
def test_every_frame_function_refuses_a_bad_array_naming_it(user, bad):
    make, error, message = BAD_FRAMES[bad]
    with pytest.raises(error, match=message):
        FRAME_USERS[user](make())


def test_an_absurd_frame_is_refused_before_any_memory_is_taken():
    """A 9000 x 9000 view of one byte: refusing it must not copy it (it would be 81 MB)."""
    frame = np.broadcast_to(np.uint8(0), (9000, 9000))
    assert frame.size > MAX_PIXELS
    start = time.perf_counter()
    with pytest.raises(ValueError, match=r"81000000 pixels .* at most 64000000"):
        vl.Recognizer(vl.builtin_targets()).recognize(frame)
    assert time.perf_counter() - start < 0.5


@pytest.mark.parametrize("user", ["recognize", "apply", "extract_edges", "analyse_line"])
def test_a_colour_frame_is_refused_with_the_conversion_to_use(user):
    with pytest.raises(ValueError, match=r"colour image of shape \(20, 20, 3\).*to_gray"):
        FRAME_USERS[user](np.zeros((20, 20, 3), np.uint8))


def test_to_gray_is_the_documented_conversion_of_colour_frames(lab):
    bgr = np.dstack([lab, lab, lab])
    assert np.array_equal(vl.to_gray(bgr), lab)
    bgra = np.dstack([bgr, np.full_like(lab, 255)])
    assert np.array_equal(vl.to_gray(bgra), lab)


def test_non_contiguous_and_read_only_frames_give_the_same_answer(recognizer, lab):
    expected = recognizer.recognize(lab).detections
    wide = np.zeros((480, 1024), np.uint8)
    wide[:, ::2] = lab
    strided = wide[:, ::2]
    assert not strided.flags.c_contiguous
    frozen = lab.copy()
    frozen.flags.writeable = False
    assert recognizer.recognize(strided).detections == expected
    assert recognizer.recognize(frozen).detections == expected
    assert recognizer.recognize(np.asfortranarray(lab)).detections == expected
    assert expected


def test_a_transposed_view_is_the_transposed_frame(recognizer, lab):
    assert recognizer.recognize(lab.T).detections == recognizer.recognize(lab.T.copy()).detections


def test_a_uint16_reading_above_1023_is_refused_by_a_10_bit_table():
    table = vl.LogTable.from_response(TABLE_4_1_READINGS * 4, 10**TABLE_4_1_LOG_O, bits=10)
    frame = np.full((20, 20), 1023, np.uint16)
    assert table.apply(frame).max() == 255
    frame[3, 4] = 1024
    with pytest.raises(ValueError, match="reading 1024, above 1023"):
        table.apply(frame)
    with pytest.raises(ValueError, match="reading 1024, above 1023"):
        vl.Recognizer([vl.builtin_target("outlet")], table=table).recognize(frame)
    with pytest.raises(ValueError, match="reading 1024, above 1023"):
        teach.dim_frame(frame, table, 0.5)


def test_an_8_bit_table_refuses_uint16_frames_in_every_user():
    frame = np.full((20, 20), 1000, np.uint16)
    for user in ("recognize", "apply", "dim_frame"):
        with pytest.raises(TypeError, match="must have dtype uint8, got uint16"):
            FRAME_USERS[user](frame)


@pytest.mark.parametrize("shape", [(1, 1), (1, 2), (2, 1), (2, 2), (9, 9), (1, 600), (600, 1)])
def test_tiny_frames_give_no_detections(recognizer, shape):
    rng = np.random.default_rng(sum(shape))
    result = recognizer.recognize(rng.integers(0, 256, shape, dtype=np.uint8))
    assert result.detections == []
    assert result.shape == shape


@pytest.mark.parametrize("length", range(3, 9))
@pytest.mark.parametrize("axis", ["rows", "cols"])
def test_lines_narrower_than_the_contrast_window_give_no_edges(length, axis):
    """A step on a line of 3 to 8 pixels: no edge can be measured (eq. 4-7 needs 9)."""
    line = np.zeros(length, np.uint8)
    line[length // 2 :] = 255
    log = np.tile(line, (5, 1)) if axis == "rows" else np.tile(line[:, None], (1, 5))
    assert len(vl.extract_edges(log, axis=axis, threshold=10, min_contrast=0)) == 0


def test_a_frame_eight_pixels_wide_gives_no_detections(recognizer):
    frame = np.zeros((50, 8), np.uint8)
    frame[:, 4:] = 255
    assert recognizer.recognize(frame).detections == []


def test_a_region_narrower_than_the_window_inside_a_wide_frame_is_fine(recognizer, lab):
    for region in [(0, 0, 1, 480), (0, 0, 5, 480), (507, 0, 512, 480), (0, 0, 512, 1)]:
        assert recognizer.recognize(lab, regions=[region]).detections == []


@pytest.mark.parametrize(
    ("regions", "message"),
    [
        ([(0, 0, 600, 10)], r"0 <= x0 < x1 <= 512"),
        ([(5, 5, 5, 5)], r"0 <= x0 < x1"),
        ([(1, 2, 3)], "four integers"),
        ([None], "four integers"),
        (["1234"], "four integers"),
        ([(0, 0, 9.5, 9)], "four integers"),
        ([(0, 0, 10, 10, 12)], "four integers"),
    ],
)
def test_bad_regions_are_refused_naming_them(recognizer, lab, regions, message):
    with pytest.raises((TypeError, ValueError), match=rf"`regions`.*{message}|{message}"):
        recognizer.recognize(lab, regions=regions)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda c: c.bearing(np.nan, 0.0), "`u` must be finite"),
        (lambda c: c.bearings(np.array([1.0, np.inf]), np.zeros(2)), "must be finite"),
        (lambda c: Camera(10**9, 480, 500, 500, 256, 240), r"`width` must be in \[1, 100000\]"),
        (lambda c: vl.resect(np.array([np.nan, 0, 1]), np.eye(3)[:, :2]), "`bearings`.*finite"),
        (lambda c: vl.pose.chi2_quantile(np.nan, 2), "`p` must be finite"),
        (lambda c: vl.pose.chi2_quantile(1.0, 2), "`p` must be below 1"),
        (lambda c: vl.pose.chi2_quantile(0.9, 2.5), "`dof` must be an integer"),
        (lambda c: teach.scaled_frame(np.zeros((10, 10), np.uint8), 0.0), "`scale`"),
        (lambda c: capture.fit_frame(np.zeros((10, 10), np.uint8), (0, 480)), "`size`"),
    ],
)
def test_numbers_outside_their_range_are_refused(call, message):
    with pytest.raises((TypeError, ValueError), match=message):
        call(Camera.thesis())


def test_scaling_a_one_pixel_frame_keeps_one_pixel():
    assert teach.scaled_frame(np.full((1, 1), 7, np.uint8), 0.5).shape == (1, 1)
    assert teach.scaled_frame(np.zeros((10, 20), np.uint8), 0.5).shape == (5, 10)


# ---------------------------------------------------------------------------------------------
# Properties of the recognizer over arbitrary frames

SIDES_ = st.integers(1, 600)
SWAPPABLE = {
    "gray-squares-a": "gray-squares",
    "gray-squares-b": "gray-squares",
    "switch-plate": "switch-plate",
    "machine-label": "machine-label",
    "wang-two-bar": "wang-two-bar",
}


@st.composite
def frames(draw_):
    kind = draw_(st.sampled_from(["mark", "noise", "blocks", "constant"]))
    if kind == "mark":
        shape = (draw_(st.integers(30, 600)), draw_(st.integers(30, 600)))
        mark = draw_(st.sampled_from(sorted(set(SWAPPABLE.values()) | {"outlet"})))
        whole = draw(mark, draw_(st.floats(1.0, 4.0)), seed=draw_(st.integers(0, 100)))
        top = max(0, 240 - draw_(st.integers(0, shape[0])))
        left = max(0, 256 - draw_(st.integers(0, shape[1])))
        return whole[top : top + shape[0], left : left + shape[1]]
    shape = (draw_(SIDES_), draw_(SIDES_))
    if kind == "constant":
        return np.full(shape, draw_(st.integers(0, 255)), np.uint8)
    rng = np.random.default_rng(draw_(st.integers(0, 2**32 - 1)))
    if kind == "noise":
        return rng.integers(0, 256, shape, dtype=np.uint8)
    cell = draw_(st.integers(2, 40))
    small = rng.choice([10, 40, 90, 160, 230], size=(-(-shape[0] // cell), -(-shape[1] // cell)))
    return np.kron(small, np.ones((cell, cell)))[: shape[0], : shape[1]].astype(np.uint8)


@settings(FAST, max_examples=60)
@given(frame=frames())
def test_recognize_never_raises_boxes_lie_inside_and_answers_repeat(recognizer, frame):
    first = recognizer.recognize(frame)
    height, width = frame.shape
    assert first.shape == (height, width)
    for d in first.detections:
        x0, y0, x1, y1 = d.box
        assert -0.5 <= x0 <= x1 <= width - 0.5 and -0.5 <= y0 <= y1 <= height - 0.5, d
        e0, f0, e1, f1 = d.extent
        assert e0 <= x0 and f0 <= y0 and x1 <= e1 and y1 <= f1, d
        assert -0.5 <= e0 <= e1 <= width - 0.5 and -0.5 <= f0 <= f1 <= height - 0.5, d
        # the built-in anchors lie within 2 % of the extent's size of it (gray-squares-a: 1.012)
        du, dv = 0.02 * (e1 - e0), 0.02 * (f1 - f0)
        assert e0 - du <= d.center[0] <= e1 + du and f0 - dv <= d.center[1] <= f1 + dv, d
    again = recognizer.recognize(frame.copy())
    assert again.detections == first.detections
    assert again.dark_fraction == first.dark_fraction


RESPONSE_TABLE = vl.LogTable.from_response(TABLE_4_1_READINGS, 10**TABLE_4_1_LOG_O)
FINE_READING = 29
"""From reading 29 up, one reading step of Table 4.1's response is at most 1.7 log levels."""


def _response_reading(brightness: np.ndarray) -> np.ndarray:
    """The reading of Table 4.1's camera (the response RESPONSE_TABLE was built from)."""
    log_o = np.log10(brightness)
    reading = np.interp(log_o, TABLE_4_1_LOG_O[::-1], TABLE_4_1_READINGS[::-1])
    return np.round(reading).astype(np.uint8)


@settings(max_examples=60, deadline=None)
@given(
    dark=st.floats(float(TABLE_4_1_LOG_O[-1]), float(TABLE_4_1_LOG_O[0])),
    step=st.floats(0.3, 2.0),
    light=st.floats(-1.5, 0.0),
    rising=st.booleans(),
)
def test_scaling_the_light_leaves_the_contrast_within_2_levels(dark, step, light, rising):
    """ΔB = A·log10(O_bright / O_dark) (eq. 4-3, 4-6) does not depend on the light's level.

    Both sides stay where the table is fine and unsaturated: readings 29 to 254.
    """
    sides = 10 ** np.array([dark, dark + step])
    contrasts = []
    for factor in (1.0, 10**light):
        readings = _response_reading(sides * factor)
        if readings.min() < FINE_READING or readings.max() >= 255:
            return
        line = np.repeat(readings if rising else readings[::-1], 12)[None, :]
        edges = vl.extract_edges(RESPONSE_TABLE.apply(line), threshold=2, min_contrast=0)
        if len(edges) != 1:
            return
        contrasts.append(float(edges.contrast[0]))
    expected = RESPONSE_TABLE.coefficients[0] * step
    assert abs(contrasts[0] - contrasts[1]) <= 2.0
    assert abs(contrasts[0] - expected) <= 2.5


def _with_margin(target: vl.Target, margin: float) -> vl.Target:
    """The target with its first horizontal alternative, and local areas grown by ``margin``.

    A wide local area holds the whole other find whichever identifier scans first.
    """
    return dataclasses.replace(
        target,
        horizontal=tuple(dataclasses.replace(i, margin=margin) for i in target.horizontal[:1]),
        vertical=tuple(dataclasses.replace(i, margin=margin) for i in target.vertical),
        geometry=Geometry(),
    )


def _swapped(target: vl.Target) -> vl.Target:
    return dataclasses.replace(target, horizontal=target.vertical, vertical=target.horizontal)


@settings(max_examples=12, deadline=None)
@given(
    name=st.sampled_from(sorted(SWAPPABLE)),
    distance=st.floats(1.5, 3.0),
    light=st.floats(0.5, 1.0),
    seed=st.integers(0, 1000),
)
def test_a_target_with_rows_and_columns_swapped_finds_the_transposed_frame(
    name, distance, light, seed
):
    target = _with_margin(vl.builtin_target(name), 3.0)
    frame = draw(SWAPPABLE[name], distance, illumination=light, seed=seed)
    found = vl.Recognizer([target]).recognize(frame).detections
    assert len(found) == 1
    d = found[0]
    mirrored = vl.Recognizer([_swapped(target)]).recognize(np.ascontiguousarray(frame.T))
    x0, y0, x1, y1 = d.extent
    # the mark is found at the transposed place with evidence both ways; the line counts are
    # not swapped exactly: a horizontal find counts when a vertical one confirms it in its
    # local area, a vertical find is the best cluster of the area, so which clusters count
    # depends on the direction scanned first
    matching = [
        t
        for t in mirrored.detections
        if np.allclose(t.extent, (y0, x0, y1, x1), atol=1.0)
        and t.lines["vertical"] > 0
        and t.lines["horizontal"] > 0
    ]
    assert matching, (d, mirrored.detections)
    assert mirrored.detections[0] is matching[0]


# ---------------------------------------------------------------------------------------------
# Hand-edited files

GOOD_TARGET = (TARGETS / "outlet.yaml").read_text()
GOOD_CAMERA = "width: 512\nheight: 480\nfx: 930\nfy: 1160\ncx: 255.5\ncy: 239.5\ndistortion: []\n"
GOOD_MAP = "marks:\n  - {id: a, target: outlet, x: 1.0, y: 2.0}\n"
LOADERS = {
    "target": (vl.load_target, GOOD_TARGET),
    "table": (vl.LogTable.load, (_resources.data_dir("calibration") / "pulnix-tm450-matrox.yaml")),
    "camera": (Camera.load, GOOD_CAMERA),
    "map": (MarkMap.load, GOOD_MAP),
}


def _good_text(kind: str) -> str:
    text = LOADERS[kind][1]
    return text.read_text() if isinstance(text, Path) else text


def _billion_laughs() -> str:
    """437 bytes that expand to 9**10 (3.4 billion) strings."""
    lines = ['l0: &l0 ["ha", "ha", "ha", "ha", "ha", "ha", "ha", "ha", "ha"]']
    lines += [f"l{i}: &l{i} [" + ", ".join([f"*l{i - 1}"] * 9) + "]" for i in range(1, 10)]
    return "\n".join(lines) + "\nname: *l9\n"


def _first_key_line(text: str) -> str:
    return next(ln for ln in text.splitlines() if ln[:1].isalpha()) + "\n"


FILE_CASES = {
    "unknown key": (lambda good: good + "colour: red\n", "colour"),
    "duplicate key": (lambda good: good + _first_key_line(good), "key '.*' appears twice"),
    "not a mapping": (lambda good: "- 1\n- 2\n", "expected a mapping of keys, got list"),
    "empty": (lambda good: "", "the file is empty"),
    "only comments": (lambda good: "# nothing here\n\n", "the file is empty"),
    "not YAML": (lambda good: "name: [unclosed\n", r"not valid YAML \(.*line 2"),
    "python tag": (lambda good: "!!python/object:os.system 'ls'\n", "not valid YAML"),
    "billion laughs": (lambda good: _billion_laughs(), f"more than {MAX_NODES} values"),
    "deep": (lambda good: "name: " + "[" * 40 + "]" * 40 + "\n", "nested too deeply"),
    "very deep": (lambda good: "name: " + "[" * 5000 + "]" * 5000 + "\n", "nest"),
    "too large": (lambda good: "a: " + "x" * 1_100_000 + "\n", "bytes is too large"),
}


@pytest.mark.parametrize("case", sorted(FILE_CASES))
@pytest.mark.parametrize("kind", sorted(LOADERS))
def test_a_malformed_file_is_refused_naming_the_file_and_the_problem(tmp_path, kind, case):
    make, message = FILE_CASES[case]
    path = tmp_path / f"{kind}.yaml"
    path.write_text(make(_good_text(kind)))
    start = time.perf_counter()
    with pytest.raises(ValueError, match=message) as info:
        LOADERS[kind][0](path)
    assert str(info.value).startswith(str(path))
    assert "\n" not in str(info.value)
    assert time.perf_counter() - start < 2.0


def test_the_good_files_load_with_what_they_say(tmp_path, appendix_c):
    def written(kind):
        path = tmp_path / f"{kind}.yaml"
        path.write_text(_good_text(kind))
        return LOADERS[kind][0](path)

    target = written("target")
    assert target.name == "outlet" and target.source.endswith("target.yaml")
    primary, *rest = target.horizontal[0].edges
    assert (primary.direction, primary.contrast) == (-1, (100.0, 190.0))
    assert [e.ratio for e in rest] == [None, (3.1, 4.8), (4.0, 6.0)]
    table = written("table")
    assert table.bits == 8 and table.name == "pulnix-tm450-matrox"
    assert all(int(table.values[r]) == c for r, c in appendix_c.items())
    camera = written("camera")
    assert (camera.width, camera.height, camera.fx, camera.fy) == (512, 480, 930, 1160)
    assert (camera.cx, camera.cy, camera.distortion) == (255.5, 239.5, None)
    (mark,) = written("map").marks
    assert (mark.id, mark.target, mark.x, mark.y) == ("a", "outlet", 1.0, 2.0)


@pytest.mark.parametrize("kind", sorted(LOADERS))
def test_missing_files_directories_and_binary_files_are_refused(tmp_path, kind):
    load = LOADERS[kind][0]
    with pytest.raises(ValueError, match=r"missing\.yaml: no such file"):
        load(tmp_path / "missing.yaml")
    with pytest.raises(ValueError, match="is a directory, expected a YAML file"):
        load(tmp_path)
    binary = tmp_path / "binary.yaml"
    binary.write_bytes(b"\xff\xfe\x00\x01\x89PNG")
    with pytest.raises(ValueError, match="binary.yaml: not a UTF-8 text file"):
        load(binary)


def test_an_unreadable_file_is_refused_as_permission_denied(tmp_path, monkeypatch):
    """The tests run as root, where ``chmod 000`` does not stop a read, so the read is made to
    fail as it would for another user: ``Path.read_text`` raising ``PermissionError``."""
    path = tmp_path / "locked.yaml"
    path.write_text(GOOD_TARGET)

    def refuse(self, *args, **kwargs):
        raise PermissionError(13, "Permission denied", str(self))

    monkeypatch.setattr(Path, "read_text", refuse)
    with pytest.raises(TargetFileError, match=r"locked\.yaml: permission denied"):
        vl.load_target(path)
    with pytest.raises(ValueError, match=r"locked\.yaml: permission denied"):
        MarkMap.load(path)


def test_anchors_that_stay_small_are_still_allowed(tmp_path):
    text = GOOD_TARGET.split("vertical:")[0].replace("  edges:", "  edges: &edges", 1)
    path = tmp_path / "anchored.yaml"
    path.write_text(text + "vertical:\n  min_lines: 3\n  edges: *edges\n")
    target = vl.load_target(path)
    assert target.vertical[0].edges == target.horizontal[0].edges


def test_the_depth_limit_leaves_room_for_the_real_files(tmp_path):
    path = tmp_path / "deep.yaml"
    path.write_text("a: " + "[" * (MAX_DEPTH - 1) + "]" * (MAX_DEPTH - 1) + "\n")
    assert read_yaml_mapping(path) == {"a": _nested(MAX_DEPTH - 2)}
    path.write_text("a: " + "[" * MAX_DEPTH + "]" * MAX_DEPTH + "\n")
    with pytest.raises(ValueError, match=f"more than {MAX_DEPTH} levels"):
        read_yaml_mapping(path)


def _nested(depth: int) -> list:
    value: list = []
    for _ in range(depth):
        value = [value]
    return value


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (
            ("contrast: [100, 190]", "contrast: [190, 100]"),
            r"contrast: expected a range .*min <= max",
        ),
        (("contrast: [100, 190]", "contrast: [100, 900]"), r"within \[0, 255\]"),
        (("contrast: [100, 190]", "contrast: 100"), r"a range \[min, max\], got 100"),
        (("contrast: [100, 190]", "contrast: [a, b]"), "of numbers"),
        (("contrast: [100, 190]", "contrast: [.nan, 3]"), "of numbers"),
        (("direction: falling", "direction: down"), "rising or falling, got 'down'"),
        (("min_lines: 4", "min_lines: four"), "min_lines: expected an integer"),
        (("min_lines: 4", "min_lines: 0"), "an integer >= 1, got 0"),
        (("min_lines: 4", "min_lines: true"), "an integer, got True"),
    ],
)
def test_wrong_types_and_inverted_ranges_in_a_target_are_refused_with_the_key(
    tmp_path, edit, message
):
    old, new = edit
    assert old in GOOD_TARGET
    path = tmp_path / "edited.yaml"
    path.write_text(GOOD_TARGET.replace(old, new, 1))
    with pytest.raises(TargetFileError, match=message):
        vl.load_target(path)


def test_builtin_targets_refuse_two_files_with_one_name(tmp_path, monkeypatch):
    (tmp_path / "a.yaml").write_text(GOOD_TARGET)
    (tmp_path / "b.yaml").write_text(GOOD_TARGET)
    monkeypatch.setattr(vl.targets, "data_dir", lambda name: tmp_path)
    with pytest.raises(TargetFileError, match=r"b\.yaml: target name 'outlet' is also used by"):
        vl.builtin_targets()


def test_the_recognizer_refuses_two_targets_with_one_name():
    outlet = vl.builtin_target("outlet")
    with pytest.raises(ValueError, match=r"`targets` names \['outlet'\] more than once"):
        vl.Recognizer([outlet, dataclasses.replace(outlet, description="copy")])


# ---------------------------------------------------------------------------------------------
# Image files


@pytest.fixture(scope="module")
def image_files(tmp_path_factory, lab):
    folder = tmp_path_factory.mktemp("images")
    good_png = cv2.imencode(".png", lab)[1].tobytes()
    good_jpg = (DATA / "left01.jpg").read_bytes()
    files = {
        "good.png": good_png,
        "truncated.png": good_png[: len(good_png) // 3],
        "truncated.jpg": good_jpg[:200],
        "corrupt.png": b"\x89PNG\r\n\x1a\n" + bytes(range(256)) * 4,
        "empty.png": b"",
        "text.png": b"not an image at all\n",
    }
    for name, data in files.items():
        (folder / name).write_bytes(data)
    (folder / "folder.png").mkdir()
    return folder


@pytest.mark.parametrize(
    ("name", "message"),
    [
        ("truncated.png", "a truncated PNG: it ends inside its IDAT chunk"),
        ("truncated.jpg", "not a readable image"),
        ("corrupt.png", "a corrupt PNG: the chunk at byte 8 has no chunk type"),
        ("empty.png", "not a readable image"),
        ("text.png", "not a readable image"),
        ("folder.png", "directory"),
        ("missing.png", "No such file|no such file"),
    ],
)
def test_bad_image_files_are_refused_naming_the_file(image_files, name, message):
    path = image_files / name
    for bits in (None, 8, 10):
        with pytest.raises(capture.ImageFileError, match=message) as info:
            capture.read_image(path, bits=bits)
        assert str(info.value).startswith(f"{path}: ") and info.value.path == str(path)


@pytest.mark.parametrize("name", ["truncated.png", "truncated.jpg", "corrupt.png", "text.png"])
def test_a_bad_image_prints_the_projects_line_and_nothing_of_the_decoders(image_files, name, capfd):
    """libpng and OpenCV write their own lines to the process's stderr (file descriptor 2):
    none of them comes before the one line that names the file."""
    from vislandmark.cli import main

    capfd.readouterr()
    assert main(["recognize", str(image_files / name)]) == 2
    err = capfd.readouterr().err
    assert err.count("\n") == 1 and err.startswith("vislandmark: error: "), err
    assert name in err


def test_a_good_image_file_reads_back(image_files, lab):
    assert np.array_equal(capture.read_image(image_files / "good.png"), lab)
    assert np.array_equal(capture.read_image(image_files / "good.png", bits=8), lab)


def test_a_device_index_out_of_range_is_refused_before_opening_it():
    with pytest.raises(ValueError, match="device index must be from 0 to 4095"):
        capture.open_source("99999999999999999999")
    with pytest.raises(ValueError, match=r"`spec` must be a device index from 0 to 4095"):
        capture.open_source(10**6)


def test_a_batch_whose_worker_dies_ends_with_one_message(image_files, tmp_path, monkeypatch):
    from concurrent.futures.process import BrokenProcessPool

    from vislandmark.apps import batch

    def die(*args, **kwargs):
        raise BrokenProcessPool("killed")

    monkeypatch.setattr(batch, "_write_in_order", die)
    out = tmp_path / "out.jsonl"
    rec = vl.Recognizer([vl.builtin_target("outlet")])
    with pytest.raises(OSError, match=r"out\.jsonl: a worker process ended abruptly .*resume"):
        batch.run_batch([str(image_files / "good.png")], rec, out, workers=1)


def test_regions_must_be_a_sequence_of_boxes(recognizer):
    frame = np.zeros((20, 20), np.uint8)
    with pytest.raises(TypeError, match="`regions` must be a sequence"):
        recognizer.recognize(frame, regions=5)
    with pytest.raises(ValueError, match="`regions`"):
        recognizer.recognize(frame, regions=[(0, 0, 30, 5)])
