"""The map file written by MarkMap.save reads back, with MarkMap.load, as an equal map."""

from __future__ import annotations

import math

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from vislandmark.pose import Mark, MarkMap

AWKWARD_IDS = ["007", "1", "1.5", "1e3", "yes", "null", "~", "a: b", "#x", "- a", " lead", "Zürich"]


def _round_trip(mark_map: MarkMap, tmp_path) -> tuple[MarkMap, str]:
    path = tmp_path / "map.yaml"
    mark_map.save(path)
    return MarkMap.load(path), path.read_text(encoding="utf-8")


def test_awkward_ids_names_and_missing_values_read_back_equal(tmp_path):
    marks = [
        Mark(mark_id, f"target {i}", float(i), -0.1 * i, height=None if i % 2 else 0.1 + 0.2)
        for i, mark_id in enumerate(AWKWARD_IDS)
    ]
    marks.append(Mark("quoted", 'say "hi": it\'s', 1e-300, -1e10, facing=None))
    original = MarkMap(
        marks, name='lab "B": north wing', description="Halle 3 – Süd\nsecond line: ✓"
    )
    back, text = _round_trip(original, tmp_path)
    assert back == original
    assert [m.id for m in back] == AWKWARD_IDS + ["quoted"]
    assert all(isinstance(m.id, str) for m in back)
    assert "Zürich" in text and "!!" not in text
    assert "height" not in yaml.safe_load(text)["marks"][1]


@pytest.mark.parametrize("degrees", [-179.9, 180.0, -180.0, 0.0, 90.0, 12.345])
def test_a_facing_in_degrees_is_written_as_given_and_reads_back_exactly(tmp_path, degrees):
    original = MarkMap([Mark("A", "plate", 0.0, 3.0, height=1.2, facing=math.radians(degrees))])
    back, text = _round_trip(original, tmp_path)
    assert back == original
    assert back[0].facing == math.radians(degrees)
    assert yaml.safe_load(text)["marks"][0]["facing"] == degrees


@settings(max_examples=200, deadline=None)
@given(st.floats(-10.0, 10.0, allow_nan=False))
def test_any_facing_in_radians_reads_back_within_one_unit_in_the_last_place(facing):
    entry = MarkMap([Mark("A", "t", 0.0, 0.0, facing=facing)]).to_dict()["marks"][0]
    assert abs(math.radians(entry["facing"]) - facing) <= math.ulp(facing)


def test_a_loaded_file_saved_again_reads_back_equal(tmp_path):
    source = tmp_path / "source.yaml"
    source.write_text(
        "name: lab\nmarks:\n"
        "  - {id: A, target: plate, x: 0.0, y: 3.0, height: 1.2, facing: -90}\n"
        "  - {id: 2, target: plate, x: 2, y: 3.0}\n",
        encoding="utf-8",
    )
    original = MarkMap.load(source)
    back, text = _round_trip(original, tmp_path)
    assert back == original and back.get("2").height is None
    assert yaml.safe_load(text)["marks"][1]["id"] == "2"


def test_to_dict_holds_the_file_keys_and_leaves_out_empty_ones():
    m = MarkMap([Mark("A", "plate", 1.0, 2.0), Mark("B", "plate", 3.0, 4.0, 0.5, math.pi / 2)])
    assert m.to_dict() == {
        "marks": [
            {"id": "A", "target": "plate", "x": 1.0, "y": 2.0},
            {"id": "B", "target": "plate", "x": 3.0, "y": 4.0, "height": 0.5, "facing": 90.0},
        ]
    }
    assert MarkMap(m.marks, name="n", description="d").to_dict()["name"] == "n"


def test_a_file_that_cannot_be_written_is_named(tmp_path):
    m = MarkMap([Mark("A", "plate", 1.0, 2.0)])
    missing = tmp_path / "no" / "such" / "map.yaml"
    with pytest.raises(ValueError, match=f"^{missing}: cannot be written"):
        m.save(missing)
    with pytest.raises(ValueError, match=f"^{tmp_path}: cannot be written"):
        m.save(tmp_path)
    assert not missing.parent.exists()


def test_an_empty_map_or_a_non_string_name_is_refused(tmp_path):
    with pytest.raises(ValueError, match="at least one mark"):
        MarkMap([]).save(tmp_path / "map.yaml")
    assert not (tmp_path / "map.yaml").exists()
    with pytest.raises(TypeError, match="`name`"):
        MarkMap([Mark("A", "t", 0.0, 0.0)], name=None)


def test_std_and_seen_read_back_equal_and_give_the_covariance(tmp_path):
    original = MarkMap(
        [
            Mark("A", "plate", 0.0, 3.0, height=1.2, std=(0.012, 0.031), seen=41),
            Mark("B", "plate", 2.0, 3.0, std=[1e-4, 2.5]),
            Mark("C", "plate", 4.0, 3.0, seen=1),
            Mark("D", "plate", 6.0, 3.0),
        ]
    )
    back, text = _round_trip(original, tmp_path)
    assert back == original
    entries = yaml.safe_load(text)["marks"]
    assert entries[0]["std"] == [0.012, 0.031] and entries[0]["seen"] == 41
    assert (
        "seen" not in entries[1]
        and "std" not in entries[2]
        and set(entries[3])
        == {
            "id",
            "target",
            "x",
            "y",
        }
    )
    assert back[1].std == (1e-4, 2.5) and isinstance(back[1].std, tuple)
    assert back[0].covariance.tolist() == [[0.012**2, 0.0], [0.0, 0.031**2]]
    assert back[2].covariance is None and back[3].covariance is None
    with pytest.raises(ValueError):
        back[0].covariance[0, 0] = 1.0


@settings(max_examples=100, deadline=None)
@given(st.floats(1e-9, 1e3), st.floats(1e-9, 1e3), st.integers(1, 10**6))
def test_any_positive_std_and_count_read_back_exactly(sx, sy, seen):
    import tempfile
    from pathlib import Path

    original = MarkMap([Mark("A", "t", 1.5, -2.0, std=(sx, sy), seen=seen)])
    with tempfile.TemporaryDirectory() as folder:
        back, _ = _round_trip(original, Path(folder))
    assert back == original and back[0].std == (sx, sy) and back[0].seen == seen


@pytest.mark.parametrize(
    "line, key, expected",
    [
        ("std: [0.01]", "std", "two positive numbers"),
        ("std: [0.01, 0.02, 0.03]", "std", "two positive numbers"),
        ("std: 0.01", "std", "two positive numbers"),
        ("std: [0.01, 0]", "std", "two positive numbers"),
        ("std: [-0.01, 0.02]", "std", "two positive numbers"),
        ("std: [0.01, .nan]", "std", "two positive numbers"),
        ("std: [0.01, .inf]", "std", "two positive numbers"),
        ("std: [true, 0.02]", "std", "two positive numbers"),
        ("std: ['0.01', 0.02]", "std", "two positive numbers"),
        ("seen: 0", "seen", "integer >= 1"),
        ("seen: 2.5", "seen", "integer >= 1"),
        ("seen: true", "seen", "integer >= 1"),
        ("seen: many", "seen", "integer >= 1"),
    ],
)
def test_a_bad_std_or_seen_is_refused_naming_the_file_and_the_key(tmp_path, line, key, expected):
    path = tmp_path / "map.yaml"
    path.write_text(
        "marks:\n  - {id: A, target: plate, x: 0.0, y: 3.0}\n"
        f"  - id: B\n    target: plate\n    x: 1.0\n    y: 3.0\n    {line}\n",
        encoding="utf-8",
    )
    with pytest.raises(ValueError, match=rf"^{path}: key `marks\[1\]\.{key}` must be .*{expected}"):
        MarkMap.load(path)


def test_a_mark_refuses_a_bad_std_or_seen_naming_the_parameter():
    for std in [(0.0, 0.1), (0.1,), (0.1, -1.0), 0.1, (0.1, float("nan"))]:
        with pytest.raises((TypeError, ValueError), match="`std`"):
            Mark("A", "t", 0.0, 0.0, std=std)
    for seen in [0, -3, 1.5, True]:
        with pytest.raises((TypeError, ValueError), match="`seen`"):
            Mark("A", "t", 0.0, 0.0, seen=seen)
