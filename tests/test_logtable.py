import numpy as np
import pytest

from vislandmark import LogTable, to_gray

LOST_ROWS = [24, 51, 78, 105, 132, 159, 186, 213]


def test_thesis_table_equals_appendix_c_on_every_surviving_row(appendix_c):
    table = LogTable.thesis()
    assert len(appendix_c) == 248
    for reading, level in appendix_c.items():
        assert table.values[reading] == level, reading


def test_lost_rows_are_the_mean_of_their_neighbours(appendix_c):
    table = LogTable.thesis()
    for r in LOST_ROWS:
        expected = (appendix_c[r - 1] + appendix_c[r + 1]) / 2
        assert abs(int(table.values[r]) - expected) <= 0.5


def test_thesis_table_is_monotone_and_identity_under_the_floor():
    values = LogTable.thesis().values.astype(int)
    assert np.all(np.diff(values) >= 0)
    assert values[:11].tolist() == list(range(11))


def half_stop_brightness(n: int) -> np.ndarray:
    return 255 * 2.0 ** (-np.arange(n) / 2)


def test_from_response_on_table_4_1_gives_the_thesis_coefficients(table_4_1):
    readings = table_4_1[:, 2]
    table = LogTable.from_response(readings, half_stop_brightness(len(readings)))
    a, b = table.coefficients
    assert a == pytest.approx(148.0, abs=0.1)
    assert b == pytest.approx(-101.1, abs=0.1)


def test_from_response_reproduces_table_4_1_and_appendix_c(table_4_1, appendix_c):
    readings = table_4_1[:, 2].astype(int)
    table = LogTable.from_response(readings, half_stop_brightness(len(readings)))
    assert np.all(np.abs(table.values[readings].astype(int) - table_4_1[:, 3]) <= 1)
    diffs = [abs(int(table.values[r]) - c) for r, c in appendix_c.items() if r >= 10]
    assert max(diffs) <= 4
    assert np.mean(diffs) <= 1.5


def test_rounded_brightness_column_misses(table_4_1):
    table = LogTable.from_response(table_4_1[:, 2], table_4_1[:, 1])
    assert table.coefficients[0] == pytest.approx(150.5, abs=0.2)


def test_from_response_leaves_readings_under_the_floor_unchanged(table_4_1):
    table = LogTable.from_response(table_4_1[:, 2], half_stop_brightness(12))
    assert table.values[:10].tolist() == list(range(10))


def test_from_response_ten_bit_has_1024_entries(table_4_1):
    readings = np.round(table_4_1[:, 2] * 1023 / 255)
    table = LogTable.from_response(readings, half_stop_brightness(12), bits=10)
    assert table.bits == 10 and table.values.shape == (1024,)
    eight = LogTable.from_response(table_4_1[:, 2], half_stop_brightness(12))
    assert np.all(np.abs(table.values[::4][11:].astype(int) - eight.values[11:]) <= 2)


@pytest.mark.parametrize(
    "readings, brightness, match",
    [
        ([255, 200], [255, 127], "at least 3 rows"),
        ([255, 200, 210, 100], [255, 180, 127, 90], "row 1: reading 200"),
        ([255, 200, 100], [255, 127], "one length"),
        ([255, 300, 100], [255, 127, 64], "row 1: reading 300 is outside"),
        ([255, 200, 100], [255, -1, 64], "row 1: brightness -1"),
        ([255, 200, 100], [255, 127, 127], "same brightness"),
    ],
)
def test_from_response_refuses_bad_data(readings, brightness, match):
    with pytest.raises(ValueError, match=match):
        LogTable.from_response(readings, brightness)


def test_log_scale_makes_contrast_independent_of_illumination(table_4_1):
    """Two patches of ratio 3 at illumination x1 and x0.3 give the same level difference."""
    table = LogTable.from_response(table_4_1[:, 2], half_stop_brightness(12))
    log_o = np.log10(half_stop_brightness(12))[::-1]
    readings = table_4_1[::-1, 2]

    def reading(brightness):
        return np.round(np.interp(np.log10(brightness), log_o, readings)).astype(np.uint8)

    bright, dark = 200.0, 200.0 / 3
    differences = []
    for light in (1.0, 0.3):
        frame = np.array([[reading(bright * light), reading(dark * light)]], dtype=np.uint8)
        log = table.apply(frame).astype(int)
        differences.append(log[0, 0] - log[0, 1])
    assert abs(differences[0] - differences[1]) <= 2
    assert differences[0] == pytest.approx(148 * np.log10(3), abs=3)


def test_apply_maps_every_pixel_through_the_table():
    table = LogTable.thesis()
    frame = np.arange(256, dtype=np.uint8).reshape(16, 16)
    assert np.array_equal(table.apply(frame), table.values.reshape(16, 16))
    assert np.array_equal(table.apply(frame[:, ::2]), table.values.reshape(16, 16)[:, ::2])


def test_apply_ten_bit(table_4_1):
    table = LogTable.from_response(
        np.round(table_4_1[:, 2] * 4.0117), half_stop_brightness(12), bits=10
    )
    frame = np.array([[0, 512, 1023]], dtype=np.uint16)
    assert table.apply(frame).tolist() == [[table.values[0], table.values[512], 255]]
    with pytest.raises(ValueError, match="reading 1024, above 1023"):
        table.apply(np.array([[1024]], dtype=np.uint16))
    with pytest.raises(TypeError, match="dtype uint16, got uint8"):
        table.apply(np.zeros((2, 2), np.uint8))


@pytest.mark.parametrize(
    "frame, error, match",
    [
        (np.zeros((4, 4), np.float32), TypeError, "dtype uint8, got float32"),
        (np.zeros((4, 4), np.int32), TypeError, "dtype uint8, got int32"),
        (np.zeros((4, 4), bool), TypeError, "dtype uint8, got bool"),
        (np.zeros((4, 4), np.uint16), TypeError, "dtype uint8, got uint16"),
        (np.zeros((4, 4, 3), np.uint8), ValueError, "colour image"),
        (np.zeros((0, 4), np.uint8), ValueError, "empty"),
        (np.zeros(4, np.uint8), ValueError, "2-dimensional"),
        ([[1, 2]], TypeError, "NumPy array"),
    ],
)
def test_apply_refuses_bad_frames(frame, error, match):
    with pytest.raises(error, match=match):
        LogTable.thesis().apply(frame)


def test_colour_conversion_is_documented_luma():
    bgr = np.zeros((2, 2, 3), np.uint8)
    bgr[..., 1] = 200
    gray = to_gray(bgr)
    assert gray.shape == (2, 2) and int(gray[0, 0]) == round(0.587 * 200)


def test_dark_fraction_counts_pixels_under_the_floor():
    table = LogTable.thesis()
    frame = np.full((10, 10), 100, np.uint8)
    frame[:3] = 5
    assert table.dark_fraction(table.apply(frame)) == pytest.approx(0.3)


def test_save_and_load_round_trip(tmp_path, table_4_1):
    table = LogTable.from_response(table_4_1[:, 2], half_stop_brightness(12), name="cam")
    path = tmp_path / "cam.yaml"
    table.save(path, description="a test camera")
    loaded = LogTable.load(path)
    assert np.array_equal(loaded.values, table.values)
    assert loaded.name == "cam" and loaded.coefficients == pytest.approx(table.coefficients, 1e-3)


@pytest.mark.parametrize(
    "text, match",
    [
        ("bits: 8\n", "missing key 'convert'"),
        ("convert: [1, 2, 3]\n", "has 3 entries"),
        ("convert: 5\n", "must be a list"),
        ("convert: [300]\n", "integers from 0 to 255"),
        ("colour: red\nconvert: []\n", "unknown key"),
        ("[1, 2]\n", "expected a mapping"),
        ("a: [\n", "not valid YAML"),
    ],
)
def test_load_refuses_malformed_files(tmp_path, text, match):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ValueError, match=match) as info:
        LogTable.load(path)
    assert str(path) in str(info.value)


def test_load_refuses_missing_file_and_directory(tmp_path):
    with pytest.raises(ValueError, match="no such file"):
        LogTable.load(tmp_path / "absent.yaml")
    with pytest.raises(ValueError, match="is a directory"):
        LogTable.load(tmp_path)
