import cv2
import numpy as np
import pytest

from vislandmark import extract_edges
from vislandmark.extraction.edgepick import pick_edges
from vislandmark.extraction.gradient import central_difference, threshold_gradient


def line_image(values) -> np.ndarray:
    return np.array([values], dtype=np.uint8)


def random_scene(seed=0, shape=(120, 160)) -> np.ndarray:
    rng = np.random.default_rng(seed)
    img = np.full(shape, 120, np.uint8)
    for _ in range(25):
        x0, y0 = rng.integers(0, shape[1]), rng.integers(0, shape[0])
        w, h = rng.integers(4, 40), rng.integers(4, 40)
        img[y0 : y0 + h, x0 : x0 + w] = rng.integers(10, 250)
    img = cv2.GaussianBlur(img, (5, 3), 0)
    return np.clip(img + rng.normal(0, 2, shape), 0, 255).astype(np.uint8)


def test_gradient_is_the_central_difference_of_eq_4_4():
    log = line_image([40] * 10 + [70, 100] + [130] * 10)
    assert central_difference(log)[0, 8:14].tolist() == [0, 30, 60, 60, 30, 0]
    row, x, sign = threshold_gradient(log, 40)
    assert x.tolist() == [10, 11] and sign.tolist() == [1, 1] and row.tolist() == [0, 0]


def test_threshold_is_strict():
    log = line_image([40] * 10 + [80] * 10)
    assert threshold_gradient(log, 40)[1].size == 0
    assert threshold_gradient(log, 39)[1].tolist() == [9, 10]


@pytest.mark.parametrize(
    "pixels, expected",
    [
        ([225, 226], [225]),  # Fig. 3.5: two pixels, the first (class A)
        ([218, 219, 220], [219]),  # Fig. 3.5: three pixels, the middle (class B)
        ([10, 11, 12, 13], [11]),  # even run: left of centre
        ([10, 11, 12, 13, 14], [12]),  # odd run: centre
        ([10, 12], [10, 12]),  # class C with the middle pixel under the threshold
        ([5], [5]),
    ],
)
def test_one_pixel_per_run_eq_4_5(pixels, expected):
    x = np.array(pixels)
    line = np.zeros_like(x)
    assert pick_edges(line, x, np.ones(x.size, np.int8))[1].tolist() == expected


def test_class_c_with_a_weaker_middle_pixel_over_the_threshold_is_one_edge():
    # G = 60, 45, 60 at x = 10, 11, 12: one run of three, edge at the middle (Fig. 4.9 C)
    log = line_image([40] * 10 + [70, 100, 115, 160] + [160] * 8)
    g = central_difference(log)[0]
    assert g[10:13].tolist() == [60, 45, 60]
    assert extract_edges(log, min_contrast=0).pos.tolist() == [11]


def test_opposite_sign_neighbours_are_two_edges():
    x = np.array([9, 10])
    out = pick_edges(np.zeros(2, int), x, np.array([1, -1], np.int8))
    assert out[1].tolist() == [9, 10] and out[2].tolist() == [1, -1]


def test_runs_do_not_join_across_lines():
    out = pick_edges(np.array([0, 1]), np.array([15, 16]), np.ones(2, np.int8))
    assert out[0].tolist() == [0, 1] and out[1].tolist() == [15, 16]


def test_high_and_low_are_means_of_pixels_3_and_4_away_eq_4_7():
    values = [50] * 12 + [52, 60, 80, 110, 140, 150, 158, 160] + [160] * 8
    log = line_image(values)
    edges = extract_edges(log, min_contrast=0)
    assert edges.pos.tolist() == [14]
    x = 14
    assert edges.high[0] == (values[x + 3] + values[x + 4]) / 2 == 154.0
    assert edges.low[0] == (values[x - 3] + values[x - 4]) / 2 == 50.0
    assert edges.contrast[0] == 104.0 and edges.level[0] == 102.0
    assert edges.direction.tolist() == [1]


def test_falling_edge_has_its_bright_side_on_the_left():
    log = line_image([200] * 10 + [60] * 10)
    edges = extract_edges(log)
    assert edges.direction.tolist() == [-1]
    assert (edges.high[0], edges.low[0]) == (200.0, 60.0)


def test_contrast_threshold_drops_weak_edges():
    log = line_image([100] * 10 + [145] * 10)
    assert extract_edges(log, threshold=40, min_contrast=45).pos.size == 1
    assert extract_edges(log, threshold=40, min_contrast=46).pos.size == 0


def test_edges_too_near_the_border_are_dropped():
    width = 20
    for step_at, kept in [(3, False), (4, True), (width - 5, True), (width - 4, False)]:
        values = [50] * (step_at + 1) + [150] * (width - step_at - 1)
        edges = extract_edges(line_image(values), min_contrast=0)
        assert (step_at in edges.pos.tolist()) is kept, step_at


def test_constant_and_tiny_images_give_no_edges():
    assert len(extract_edges(np.full((30, 40), 90, np.uint8))) == 0
    assert len(extract_edges(np.zeros((1, 1), np.uint8))) == 0
    assert len(extract_edges(np.zeros((3, 8), np.uint8), axis="cols")) == 0


def test_columns_equal_rows_of_the_transposed_frame():
    log = random_scene(1)
    cols = extract_edges(log, axis="cols")
    rows_t = extract_edges(np.ascontiguousarray(log.T), axis="rows")
    assert len(cols) > 50
    for field in ("line", "pos", "direction", "high", "low"):
        assert np.array_equal(getattr(cols, field), getattr(rows_t, field)), field
    assert cols.shape == log.shape and cols.axis == "cols"


def test_step_scans_every_nth_line():
    log = random_scene(2)
    full = extract_edges(log)
    third = extract_edges(log, step=3)
    keep = full.line % 3 == 0
    assert np.array_equal(third.line, full.line[keep])
    assert np.array_equal(third.pos, full.pos[keep])
    assert third.step == 3


@pytest.mark.parametrize("axis", ["rows", "cols"])
@pytest.mark.parametrize("roi", [(30, 20, 90, 70), (0, 0, 10, 120), (150, 100, 160, 120)])
@pytest.mark.parametrize("step", [1, 2])
def test_roi_equals_the_full_extraction_restricted_to_it(axis, roi, step):
    log = random_scene(3)
    full = extract_edges(log, axis=axis, step=step)
    part = extract_edges(log, axis=axis, step=step, roi=roi)
    x0, y0, x1, y1 = roi
    cols_of = full.pos if axis == "rows" else full.line
    rows_of = full.line if axis == "rows" else full.pos
    inside = (cols_of >= x0) & (cols_of < x1) & (rows_of >= y0) & (rows_of < y1)
    for field in ("line", "pos", "direction", "high", "low"):
        assert np.array_equal(getattr(part, field), getattr(full, field)[inside]), field


def test_edges_are_sorted_by_line_then_position():
    edges = extract_edges(random_scene(4))
    key = edges.line.astype(np.int64) * 1000 + edges.pos
    assert np.all(np.diff(key) > 0)
    assert edges.on_line(int(edges.line[0])).line.tolist() == [edges.line[0]] * len(
        edges.on_line(int(edges.line[0]))
    )


@pytest.mark.parametrize(
    "kwargs, error, match",
    [
        ({"log": np.zeros((5, 5), np.float64)}, TypeError, "`log` must have dtype uint8"),
        ({"log": np.zeros((5, 5), np.uint16)}, TypeError, "`log` must have dtype uint8"),
        ({"axis": "diagonal"}, ValueError, "`axis` must be one of 'rows', 'cols'"),
        ({"threshold": 300}, ValueError, "`threshold` must be in"),
        ({"threshold": 4.5}, TypeError, "`threshold` must be an integer"),
        ({"min_contrast": -1}, ValueError, "`min_contrast` must be in"),
        ({"step": 0}, ValueError, "`step` must be in"),
        ({"roi": (0, 0, 50, 5)}, ValueError, "`roi`"),
        ({"roi": (5, 5, 2, 8)}, ValueError, "`roi`"),
        ({"roi": "all"}, TypeError, "`roi` must be four integers"),
    ],
)
def test_extract_edges_refuses_bad_arguments(kwargs, error, match):
    args = {"log": np.zeros((10, 10), np.uint8)} | kwargs
    with pytest.raises(error, match=match):
        extract_edges(**args)


def test_column_roi_holding_no_scanned_line_gives_no_edges():
    log = random_scene(5)
    assert len(extract_edges(log, axis="cols", step=3, roi=(2, 0, 3, 120))) == 0
    assert len(extract_edges(log, axis="cols", step=100, roi=(105, 10, 130, 60))) == 0
    assert len(extract_edges(log, axis="rows", step=50, roi=(0, 51, 160, 60))) == 0


def test_the_options_are_keywords_only():
    log = np.full((3, 16), 60, np.uint8)
    log[:, 8:] = 160
    edges = extract_edges(log, axis="rows", threshold=30, min_contrast=0)
    assert edges.pos.tolist() == [7, 7, 7]
    with pytest.raises(TypeError, match="takes 1 positional argument"):
        extract_edges(log, "rows", 30, 0)
