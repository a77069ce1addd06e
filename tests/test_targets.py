import json
from pathlib import Path

import pytest
import yaml

from vislandmark.targets import (
    TargetFileError,
    builtin_target,
    builtin_targets,
    load_target,
    parse_target,
    resolve_target,
    target_schema,
)

REPO = Path(__file__).resolve().parents[1]
BUILTIN = {
    "blackboard-corner",
    "gray-squares-a",
    "gray-squares-b",
    "gray-squares-c",
    "machine-label",
    "outlet",
    "switch-plate",
    "wang-two-bar",
}

MINIMAL = {
    "name": "t",
    "horizontal": {
        "edges": [
            {"direction": "falling", "contrast": [40, 255]},
            {"side": "right", "distance": [5, 50], "direction": "rising", "contrast": [30, 255]},
            {
                "side": "left",
                "ratio": [0.8, 1.2],
                "slack": 2,
                "direction": "falling",
                "contrast": [30, 255],
                "level": [-40, 40],
            },
        ]
    },
}


def test_every_mark_of_the_thesis_is_built_in():
    assert {t.name for t in builtin_targets()} == BUILTIN


def test_builtin_target_by_name_and_unknown_name():
    assert builtin_target("outlet").name == "outlet"
    with pytest.raises(ValueError, match="no built-in target named 'door'.*gray-squares-a"):
        builtin_target("door")


def test_resolve_target_by_name_or_file(tmp_path):
    path = tmp_path / "mine.yaml"
    path.write_text(yaml.safe_dump(MINIMAL))
    assert resolve_target(str(path)).name == "t"
    assert resolve_target("outlet").name == "outlet"


def test_minimal_file_parses_with_defaults():
    target = parse_target(MINIMAL)
    ident = target.horizontal[0]
    assert (ident.step, ident.min_lines, ident.exclusive) == (1, 4, False)
    assert [e.direction for e in ident.edges] == [-1, 1, -1]
    assert ident.edges[1].side == 1 and ident.edges[1].distance == (5.0, 50.0)
    assert ident.edges[2].ratio == (0.8, 1.2) and ident.edges[2].slack == 2.0
    assert ident.edges[1].level is None and ident.edges[2].level == (-40.0, 40.0)
    assert target.vertical == ()
    assert target.anchor == (0.5, 0.5)
    assert target.vertical == () and parse_target({**MINIMAL, "anchor": [0, 1.25]}).anchor == (
        0.0,
        1.25,
    )


def test_alternatives_and_vertical():
    data = {
        **MINIMAL,
        "horizontal": [MINIMAL["horizontal"], MINIMAL["horizontal"]],
        "vertical": {**MINIMAL["horizontal"], "margin": 1.0, "min_lines": 2},
        "geometry": {"aspect": [0.5, 2]},
    }
    target = parse_target(data)
    assert len(target.horizontal) == 2
    assert target.vertical[0].margin == 1.0 and target.vertical[0].min_lines == 2
    assert target.geometry.aspect == (0.5, 2.0)


def edited(path: str, value):
    """MINIMAL with the value at a dotted path replaced (None deletes the key)."""
    data = json.loads(json.dumps(MINIMAL))
    node = data
    keys = path.replace("[", ".").replace("]", "").split(".")
    for key in keys[:-1]:
        node = node[int(key)] if key.isdigit() else node[key]
    last = keys[-1]
    if value is None:
        del node[int(last) if last.isdigit() else last]
    else:
        node[int(last) if last.isdigit() else last] = value
    return data


@pytest.mark.parametrize(
    "path, value, match",
    [
        ("name", 5, "name: expected a string"),
        ("name", None, "name: expected this key"),
        ("horizontal", None, "horizontal: expected this key"),
        ("colour", "red", "colour: expected no such key"),
        (
            "horizontal.edges",
            [MINIMAL["horizontal"]["edges"][0]],
            "horizontal.edges: expected a list of 2 to",
        ),
        (
            "horizontal.edges[0].direction",
            "up",
            "horizontal.edges\\[0\\].direction: expected rising or falling",
        ),
        (
            "horizontal.edges[0].contrast",
            [50, 10],
            "edges\\[0\\].contrast: expected a range \\[min, max\\] with min <= max",
        ),
        ("horizontal.edges[0].contrast", [10], "edges\\[0\\].contrast: expected a range"),
        ("horizontal.edges[0].contrast", [0, 300], "within \\[0, 255\\]"),
        ("horizontal.edges[0].contrast", ["a", 3], "of numbers"),
        (
            "horizontal.edges[0].side",
            "left",
            "edges\\[0\\].side: expected no such key on the primary edge",
        ),
        ("horizontal.edges[1].side", "up", "edges\\[1\\].side: expected right or left"),
        ("horizontal.edges[1].distance", None, "edges\\[1\\].distance: expected this key"),
        (
            "horizontal.edges[1].ratio",
            [1, 2],
            "edges\\[1\\].ratio: expected no such key on the "
            "second edge \\('ratio' is for the third",
        ),
        (
            "horizontal.edges[2].distance",
            [1, 2],
            "edges\\[2\\].distance: expected no such key on"
            " a third or later edge \\('distance' is for",
        ),
        ("horizontal.edges[2].ratio", [2, 1], "horizontal.edges\\[2\\].ratio: expected a range"),
        ("horizontal.edges[2].slack", -1, "edges\\[2\\].slack: expected a number >= 0"),
        ("horizontal.edges[2].level", [-300, 0], "edges\\[2\\].level: expected a range within"),
        ("horizontal.step", 0, "horizontal.step: expected an integer >= 1"),
        ("horizontal.step", 1.5, "horizontal.step: expected an integer"),
        ("horizontal.min_lines", True, "horizontal.min_lines: expected an integer"),
        ("horizontal.exclusive", "yes", "horizontal.exclusive: expected true or false"),
        ("horizontal.margin", 1.0, "horizontal.margin: expected no such key on a horizontal"),
        ("horizontal.edges[1]", "rising", "edges\\[1\\]: expected an edge"),
        ("geometry", {"aspect": [2, 1]}, "geometry.aspect: expected a range"),
        ("geometry", {"size": [2, 1]}, "geometry.size: expected no such key"),
        ("horizontal", [], "horizontal: expected an identifier or a non-empty list"),
        ("name", "tab\there", "name: expected a non-empty string of printable characters"),
        ("anchor", [0.5], "anchor: expected a point \\[fx, fy\\] of two numbers"),
        ("anchor", [0.5, True], "anchor: expected a point"),
        ("anchor", "middle", "anchor: expected a point"),
        ("anchor", [0.5, 25], "anchor: expected fractions within \\[-20, 20\\]"),
    ],
)
def test_every_validation_error_names_the_key(tmp_path, path, value, match):
    file = tmp_path / "bad.yaml"
    file.write_text(yaml.safe_dump(edited(path, value)))
    with pytest.raises(TargetFileError, match=match) as info:
        load_target(file)
    assert str(info.value).startswith(f"{file}: ")


def test_alternative_errors_carry_their_index(tmp_path):
    bad = json.loads(json.dumps(MINIMAL["horizontal"]))
    bad["edges"][2]["ratio"] = [3, 1]
    file = tmp_path / "alt.yaml"
    file.write_text(yaml.safe_dump({**MINIMAL, "horizontal": [MINIMAL["horizontal"], bad]}))
    with pytest.raises(TargetFileError, match=r"horizontal\[1\]\.edges\[2\]\.ratio"):
        load_target(file)


@pytest.mark.parametrize(
    "text, match",
    [
        ("- a\n- b\n", "expected a mapping"),
        ("name: [unclosed\n", "not valid YAML"),
        ("!!python/object:os.system 'ls'\n", "not valid YAML"),
        ("", r"bad\.yaml: the file is empty"),
    ],
)
def test_malformed_yaml_is_refused(tmp_path, text, match):
    file = tmp_path / "bad.yaml"
    file.write_text(text)
    with pytest.raises(TargetFileError, match=match):
        load_target(file)


def test_missing_file_directory_and_huge_file(tmp_path):
    with pytest.raises(TargetFileError, match="no such file"):
        load_target(tmp_path / "nope.yaml")
    with pytest.raises(TargetFileError, match="is a directory"):
        load_target(tmp_path)
    big = tmp_path / "big.yaml"
    big.write_text("description: " + "x" * 300_000 + "\n")
    with pytest.raises(TargetFileError, match="too large"):
        load_target(big)


def test_schema_file_is_the_exported_model():
    shipped = json.loads((REPO / "targets" / "target.schema.json").read_text())
    assert shipped == target_schema()


def test_schema_describes_every_key_and_forbids_others():
    schema = target_schema()
    assert schema["additionalProperties"] is False
    assert set(schema["properties"]) == {
        "name",
        "description",
        "horizontal",
        "vertical",
        "geometry",
        "anchor",
        "bands",
        "size",
    }
    later = schema["$defs"]["later"]
    assert {"ratio", "slack", "side", "direction", "contrast", "level"} == set(later["properties"])
    assert "distance" in schema["$defs"]["second"]["required"]


@pytest.mark.parametrize("value", [["rising"], {"a": 1}, 3])
def test_unhashable_or_wrong_choice_values_name_the_key(tmp_path, value):
    file = tmp_path / "bad.yaml"
    file.write_text(yaml.safe_dump(edited("horizontal.edges[0].direction", value)))
    with pytest.raises(TargetFileError, match=r"edges\[0\]\.direction: expected rising or falling"):
        load_target(file)
