"""The range from a detection's apparent height: the size in target files and maps, the
pinhole by hand, frames rendered by the simulator, the sightings."""

import math

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

import vislandmark as vl
from vislandmark import synth
from vislandmark.pose.apparent import apparent_ranges, detection_extents
from vislandmark.targets import TargetFileError, parse_target, target_yaml
from vislandmark.teach import teach_target
from vislandmark.tracking.sightings import Sightings, target_sizes

TARGET = {
    "name": "bars",
    "horizontal": {
        "edges": [
            {"direction": "rising", "contrast": [100, 190]},
            {"side": "right", "distance": [3, 40], "direction": "falling", "contrast": [100, 190]},
        ]
    },
}


@pytest.mark.parametrize(
    "size, expected",
    [
        ([-0.1, 0.2], "\\[width, height\\] within \\(0, 100\\] metres"),
        ([0.1, 0.0], "\\[width, height\\] within \\(0, 100\\] metres"),
        ([0.1], "\\[width, height\\] of two numbers"),
        ([0.1, 0.2, 0.3], "\\[width, height\\] of two numbers"),
        ("0.1, 0.2", "\\[width, height\\] of two numbers"),
        (["0.1", 0.2], "\\[width, height\\] of two numbers"),
        ([True, 0.2], "\\[width, height\\] of two numbers"),
    ],
)
def test_a_bad_size_names_the_file_and_the_key(size, expected):
    with pytest.raises(TargetFileError, match=f"^my.yaml: size: expected {expected}"):
        parse_target({**TARGET, "size": size}, source="my.yaml")


def test_a_target_without_size_reads_as_before_and_a_size_reads_back():
    assert parse_target(TARGET).size is None
    sized = parse_target({**TARGET, "size": [0.127, 0.178]})
    assert sized.size == (0.127, 0.178)
    assert parse_target(yaml.safe_load(target_yaml(sized))).size == (0.127, 0.178)
    assert "size" not in target_yaml(parse_target(TARGET))


@pytest.mark.parametrize(
    "size", ["[0.1]", "[0.1, -0.2]", "'big'", "[0.1, .nan]", "[true, 0.2]", "[0.1, 0.2, 0.3]"]
)
def test_a_bad_map_size_names_the_file_and_the_key(tmp_path, size):
    path = tmp_path / "map.yaml"
    path.write_text(f"marks:\n  - {{id: A, target: outlet, x: 1, y: 2, size: {size}}}\n")
    with pytest.raises(ValueError, match=r"map.yaml: key `marks\[0\].size` must be two positive"):
        vl.MarkMap.load(path)


def test_a_map_size_reads_and_writes_back(tmp_path):
    mark = vl.Mark("A", "outlet", 1.0, 2.0, size=(0.32, 0.088))
    path = tmp_path / "map.yaml"
    vl.MarkMap((mark,)).save(path)
    assert vl.MarkMap.load(path).marks[0].size == (0.32, 0.088)
    with pytest.raises(ValueError, match="`size` must be two"):
        vl.Mark("B", "outlet", 0.0, 0.0, size=(0.1,))


def test_every_builtin_target_has_a_size():
    assert all(t.size is not None and min(t.size) > 0 for t in vl.builtin_targets())


def pinhole(**kwargs):
    return vl.Camera(512, 480, 900.0, 1000.0, 255.5, 239.5, **kwargs)


@pytest.mark.parametrize("lateral", [-0.6, 0.0, 0.6])
@pytest.mark.parametrize("rise", [-0.3, 0.0, 0.4])
def test_the_range_of_a_pinhole_box_computed_by_hand(lateral, rise):
    camera = pinhole()
    depth, height = 2.5, 0.2  # metres along the axis; the mark's extent
    u = 255.5 - 900.0 * lateral / depth  # left of the axis is to the left in the image
    top = 239.5 - 1000.0 * (rise + height / 2) / depth
    bottom = 239.5 - 1000.0 * (rise - height / 2) / depth
    found = apparent_ranges([[u - 20, top, u + 20, bottom]], [[0.1, height]], camera)
    assert found.range[0] == pytest.approx(math.hypot(depth, lateral), rel=1e-12)
    assert 0 < found.sigma[0] < 0.1 * found.range[0]


def test_no_size_no_range_and_shapes_are_checked():
    found = apparent_ranges([[0, 0, 10, 10], [0, 0, 10, 10]], [[np.nan] * 2, [0.1, 0.1]], pinhole())
    assert np.isnan(found.range[0]) and np.isnan(found.sigma[0])
    assert np.isfinite(found.range[1])
    with pytest.raises(ValueError, match="`sizes` must have shape \\(1, 2\\)"):
        apparent_ranges([[0, 0, 10, 10]], [0.1, 0.1, 0.1], pinhole())
    with pytest.raises(ValueError, match="`sizes` must be positive"):
        apparent_ranges([[0, 0, 10, 10]], [[0.1, -0.1]], pinhole())


@settings(max_examples=60, deadline=None)
@given(
    rho=st.floats(1.0, 5.0),
    bearing=st.floats(-0.22, 0.22),
    rise=st.floats(-0.25, 0.25),
    height=st.floats(0.04, 0.3),
    tilt=st.floats(-0.1, 0.1),
    distorted=st.booleans(),
)
def test_the_range_does_not_depend_on_the_bearing_nor_the_height(
    rho, bearing, rise, height, tilt, distorted
):
    """A vertical segment at horizontal range rho gives rho at any bearing and any height,
    through any tilt and distortion: the rows are the segment's ends, projected."""
    camera = pinhole(tilt=tilt, distortion=(-0.2, 0.05, 0.0, 0.0) if distorted else None)
    xy = rho * np.array([math.cos(bearing), math.sin(bearing)])
    ends = np.array([[*xy, rise + height / 2], [*xy, rise - height / 2]])
    (u0, v0), (u1, v1) = camera.project(ends)
    u = 0.5 * (u0 + u1)
    found = apparent_ranges([[u - 5, v0, u + 5, v1]], [[0.0001, height]], camera)
    assert found.range[0] == pytest.approx(rho, rel=2e-3 if tilt or distorted else 1e-9)


def test_heights_known_narrow_the_slant():
    box = [[200.0, 150.0, 240.0, 200.0]]
    without = apparent_ranges(box, [[0.16, 0.044]], pinhole())
    level = apparent_ranges(box, [[0.16, 0.044]], pinhole(mount_height=1.0), heights=[1.0])
    assert level.range[0] == without.range[0]
    assert level.sigma[0] < without.sigma[0]


RECOGNIZER = vl.Recognizer(vl.builtin_targets(), engine="numpy")
SIZES = target_sizes(vl.builtin_targets())


def rendered_ranges(mark, distance, pan, camera):
    frame = synth.render_mark(mark, distance, pan=pan, seed=int(distance * 7 + pan + 20))
    targets = {f.target for t in frame.truth for f in t.features}
    dets = [d for d in RECOGNIZER.recognize(frame.image).detections if d.target in targets]
    extents, lines = detection_extents(dets)
    sizes = [SIZES[d.target] for d in dets]
    heights = np.full(len(dets), 1.0)  # the mark's middle, as render_mark places it
    return apparent_ranges(extents, sizes, camera, whole_lines=lines, heights=heights)


@pytest.mark.parametrize("mount_height", [None, 1.0])
@pytest.mark.parametrize("mark", ["wang-two-bar", "outlet", "gray-squares"])
def test_rendered_ranges_at_1_to_5_m_both_sides_hold_their_sigma(mark, mount_height):
    errors, normalised = [], []
    for distance in (1.0, 2.0, 3.0, 4.0, 5.0):
        for pan in (-10.0, 10.0):
            camera = vl.Camera.thesis(pan=math.radians(pan))
            if mount_height is not None:
                camera = vl.Camera(**{**camera.__dict__, "mount_height": mount_height})
            found = rendered_ranges(mark, distance, pan, camera)
            errors += list((found.range - distance) / distance)
            normalised += list((found.range - distance) / found.sigma)
    assert len(errors) >= 9
    assert np.median(np.abs(errors)) < 0.04
    assert np.max(np.abs(errors)) < 0.08
    assert np.sum(np.abs(normalised) > 3) == 0


def test_sightings_carry_ranges_with_sizes_and_nan_without():
    frame = synth.render_mark("wang-two-bar", 2.0, seed=4)
    dets = RECOGNIZER.recognize(frame.image).detections
    camera = vl.Camera.thesis()
    plain = Sightings.from_detections(dets, camera)
    assert np.isnan(plain.range).all() and np.isnan(plain.range_sigma).all()
    sized = Sightings.from_detections(dets, camera, sizes=SIZES)
    wang = sized.targets.index("wang-two-bar")
    assert sized.range[wang] == pytest.approx(2.0, rel=0.03)
    np.testing.assert_array_equal(sized.bearing, plain.bearing)
    with pytest.raises(TypeError, match="`sizes` must map target names"):
        Sightings.from_detections(dets, camera, sizes=[(0.1, 0.1)])


def test_a_taught_target_with_a_size_measures_its_range():
    """A target taught at 2 m, its size the extent it spans there, gives the range at 3 m."""
    camera = vl.Camera.thesis()
    frame = synth.render_mark("wang-two-bar", 2.0, seed=5)
    truth = frame.truth[0].box
    box = (int(truth[0]) - 3, int(truth[1]) - 3, int(truth[2]) + 4, int(truth[3]) + 4)
    taught = teach_target(frame.image, box, "my-card")
    (seen,) = vl.Recognizer([taught], engine="numpy").recognize(frame.image).detections
    extent, _ = detection_extents([seen])
    spanned = (extent[0, 3] - extent[0, 1]) * 2.0 / camera.fy  # metres, at 2 m on the axis
    sized = parse_target({**yaml.safe_load(target_yaml(taught)), "size": [0.1, spanned]})
    at = synth.render_mark("wang-two-bar", 3.0, seed=6)
    dets = vl.Recognizer([sized], engine="numpy").recognize(at.image).detections
    found = Sightings.from_detections(dets, camera, sizes=target_sizes([sized]))
    assert len(dets) == 1
    assert found.range[0] == pytest.approx(3.0, rel=0.03)
    assert abs(found.range[0] - 3.0) < 3 * found.range_sigma[0]
