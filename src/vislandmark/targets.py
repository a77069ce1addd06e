"""Target information files (thesis §5.1, Fig. 5.2): schema, reading, writing, built-in targets.

A target file holds one target: a name, one or more horizontal identifiers (alternatives), optional
vertical identifiers applied to the local area of a horizontal find, and optional geometry checks.
An identifier is a list of edges: the first is the *primary* edge; the second lies at a pixel
``distance`` on its ``side``; the third and later lie at a ``ratio`` of that distance (eq. 5-8).
The format is described once, in :data:`SCHEMA`, which both validates files and exports the JSON
Schema (:func:`target_schema`); :func:`load_target` reads a file, :func:`save_target` writes one
(:func:`target_yaml`, its text). Optional ``bands`` are identifiers that must all be found around
a find, each with nothing else on its lines near its edges (:class:`Band`).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import yaml

from ._resources import data_dir
from ._targettext import target_yaml
from ._targettypes import Band, EdgeSpec, Geometry, Identifier, Target
from ._yamlfile import read_yaml_mapping

MAX_TARGET_FILE_BYTES = 256_000
MAX_EDGES = 32
DIRECTIONS = {"rising": 1, "falling": -1}
SIDES = {"right": 1, "left": -1}


# The format, once. Each entry: key -> (kind, required, description). Kinds: "str", "bool",
# "int>=1", "number>=0", "range", "point", "size", "direction", "side", "edges", "identifiers",
# "geometry".
IDENTIFIER_KEYS: dict[str, tuple[str, bool, str]] = {
    "step": ("int>=1", False, "scan every Nth line (default 1; the thesis used 3)"),
    "min_lines": ("int>=1", False, "lines that must carry the feature at one place"),
    "exclusive": ("bool", False, "no other edge may lie between the matched edges"),
    "margin": (
        "number>=0",
        False,
        "vertical only: the local area is the horizontal find grown on every side by this "
        "fraction of its width (default 0.5)",
    ),
    "edges": ("edges", True, "the edge sequence; the first entry is the primary edge"),
}
PRIMARY_KEYS: dict[str, tuple[str, bool, str]] = {
    "direction": ("direction", True, "rising (dark to bright along the scan) or falling"),
    "contrast": ("range", True, "ΔB = high - low, log gray levels"),
}
SECOND_KEYS: dict[str, tuple[str, bool, str]] = {
    "side": ("side", True, "right or left of the primary edge (below or above, for columns)"),
    "distance": ("range", True, "l1: pixels from the primary edge"),
    **PRIMARY_KEYS,
    "level": ("range", False, "this edge's level minus the primary edge's level"),
}
LATER_KEYS: dict[str, tuple[str, bool, str]] = {
    "side": SECOND_KEYS["side"],
    "ratio": ("range", True, "l_k / l1 (eq. 5-8)"),
    "slack": ("number>=0", False, "Px of eq. 5-8, pixels (default 0)"),
    **PRIMARY_KEYS,
    "level": SECOND_KEYS["level"],
}
GEOMETRY_KEYS: dict[str, tuple[str, bool, str]] = {
    "aspect": ("range", False, "extent height / width"),
}
TOP_KEYS: dict[str, tuple[str, bool, str]] = {
    "name": ("str", True, "what detections report as target"),
    "description": ("str", False, "free text"),
    "horizontal": ("identifiers", True, "identifier applied along rows; a list = alternatives"),
    "vertical": ("identifiers", False, "identifier applied to columns of the local area"),
    "geometry": ("geometry", False, "checks on the found box"),
    "anchor": (
        "point",
        False,
        "the mark's reference point: [fx, fy], fractions of the extent's width and height "
        "from its top-left corner (default [0.5, 0.5])",
    ),
}
SCHEMA = {
    "target": TOP_KEYS,
    "identifier": IDENTIFIER_KEYS,
    "primary": PRIMARY_KEYS,
    "second": SECOND_KEYS,
    "later": LATER_KEYS,
    "geometry": GEOMETRY_KEYS,
}
IDENTIFIER_KEYS["min_share"] = (
    "number>=0",
    False,
    "vertical only: lines a find needs per pixel of the horizontal find's width (default 0)",
)
BAND_KEYS: dict[str, tuple[str, bool, str]] = {
    "axis": ("axis", True, "rows or cols: the lines that cross the band"),
    **{k: v for k, v in IDENTIFIER_KEYS.items() if k not in ("margin", "min_share")},
    "margin": ("number>=0", False, "its area: the horizontal find grown by this x its width"),
    "clear": (
        "number>=0",
        False,
        "no other edge within this x the horizontal find's width beyond the band (default 0.25)",
    ),
}
TOP_KEYS["bands"] = ("bands", False, "identifiers, all found around a find, nothing beside")
TOP_KEYS["size"] = (
    "size",
    False,
    "[width, height], metres: the physical extent a detection's extent spans (gives a range)",
)
SCHEMA["band"] = BAND_KEYS
AXES = ("rows", "cols")

RANGE_LIMITS = {
    "contrast": (0.0, 255.0),
    "level": (-255.0, 255.0),
    "distance": (0.0, 100_000.0),
    "ratio": (0.0, 1000.0),
    "aspect": (0.0, 1000.0),
}
ANCHOR_LIMIT = 20.0
"""An anchor's fractions lie within ±ANCHOR_LIMIT (a point outside the extent is allowed)."""
SIZE_LIMIT = 100.0
"""A target's size lies within (0, SIZE_LIMIT] metres on each side."""


class TargetFileError(ValueError):
    """A target file that does not follow the format; the message names the file and the key."""


def load_target(path: str | Path) -> Target:
    """Read and validate one target file.

    Parameters
    ----------
    path : str or Path
        A YAML target file (see ``docs/formats.md``, *The target file*, and :data:`SCHEMA`).

    Returns
    -------
    Target

    Raises
    ------
    TargetFileError
        Missing, unreadable, too large, not YAML, or not the format: the message names the file,
        the key (e.g. ``horizontal.edges[2].ratio``) and what was expected. Unknown keys are
        errors; nothing is guessed.
    """
    path = Path(path)
    try:
        data = read_yaml_mapping(path, max_bytes=MAX_TARGET_FILE_BYTES)
    except ValueError as exc:
        raise TargetFileError(str(exc)) from None
    return parse_target(data, source=str(path))


def parse_target(data: Any, source: str = "<target>") -> Target:
    """Validate a target given as a mapping (as read from YAML); see :func:`load_target`."""
    reader = _Reader(source)
    if not isinstance(data, dict):
        reader.fail("", f"a mapping of keys, got {type(data).__name__}")
    reader.keys(data, TOP_KEYS, "")
    name = reader.string(data["name"], "name")
    if not name.strip() or not name.isprintable():
        reader.fail("name", "a non-empty string of printable characters")
    horizontal = reader.identifiers(data["horizontal"], "horizontal", vertical=False)
    vertical = ()
    if data.get("vertical") is not None:
        vertical = reader.identifiers(data["vertical"], "vertical", vertical=True)
    geometry = Geometry()
    if data.get("geometry") is not None:
        geo = data["geometry"]
        if not isinstance(geo, dict):
            reader.fail("geometry", f"a mapping, got {type(geo).__name__}")
        reader.keys(geo, GEOMETRY_KEYS, "geometry")
        aspect = reader.range(geo["aspect"], "geometry.aspect") if "aspect" in geo else None
        geometry = Geometry(aspect=aspect)
    description = reader.string(data.get("description", ""), "description")
    anchor = reader.point(data["anchor"], "anchor") if "anchor" in data else (0.5, 0.5)
    bands = reader.bands(data["bands"], "bands") if data.get("bands") is not None else ()
    size = reader.size(data["size"], "size") if "size" in data else None
    return Target(
        name=name,
        horizontal=horizontal,
        vertical=vertical,
        geometry=geometry,
        description=description,
        source=source,
        anchor=anchor,
        bands=bands,
        size=size,
    )


def save_target(target: Target, path: str | Path) -> Path:
    """Write a target file, one that :func:`load_target` reads back as ``target``.

    Parameters
    ----------
    target : Target
        The target.
    path : str or Path
        The file to write (replaced if it exists).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    OSError
        The file cannot be written.
    """
    path = Path(path)
    text = target_yaml(target)
    parse_target(yaml.safe_load(text), source=str(path))  # what is written reads back
    path.write_text(text, encoding="utf-8")
    return path


def builtin_targets() -> list[Target]:
    """Every target shipped in ``targets/``, sorted by name."""
    targets = [load_target(p) for p in sorted(data_dir("targets").glob("*.yaml"))]
    seen: dict[str, str] = {}
    for t in targets:
        if t.name in seen:
            raise TargetFileError(
                f"{t.source}: target name {t.name!r} is also used by {seen[t.name]}"
            )
        seen[t.name] = t.source
    return sorted(targets, key=lambda t: t.name)


def builtin_target(name: str) -> Target:
    """The built-in target called ``name`` (see ``vislandmark targets``)."""
    targets = {t.name: t for t in builtin_targets()}
    if name not in targets:
        raise ValueError(
            f"no built-in target named {name!r}; the built-in targets are "
            + ", ".join(sorted(targets))
        )
    return targets[name]


def resolve_target(name_or_file: str) -> Target:
    """A built-in target by name, or a target file by path (anything ending .yaml/.yml)."""
    if name_or_file.endswith((".yaml", ".yml")) or Path(name_or_file).exists():
        return load_target(name_or_file)
    return builtin_target(name_or_file)


def target_schema() -> dict:
    """The JSON Schema (draft 2020-12) of the target file format, from :data:`SCHEMA`."""
    range_schema = {
        "type": "array",
        "items": {"type": "number"},
        "minItems": 2,
        "maxItems": 2,
        "description": "inclusive [min, max]",
    }
    kinds = {
        "str": {"type": "string"},
        "bool": {"type": "boolean"},
        "int>=1": {"type": "integer", "minimum": 1},
        "number>=0": {"type": "number", "minimum": 0},
        "range": range_schema,
        "direction": {"enum": list(DIRECTIONS)},
        "side": {"enum": list(SIDES)},
        "edges": {
            "type": "array",
            "minItems": 2,
            "maxItems": MAX_EDGES,
            "prefixItems": [{"$ref": "#/$defs/primary"}, {"$ref": "#/$defs/second"}],
            "items": {"$ref": "#/$defs/later"},
        },
        "identifiers": {
            "oneOf": [
                {"$ref": "#/$defs/identifier"},
                {"type": "array", "minItems": 1, "items": {"$ref": "#/$defs/identifier"}},
            ]
        },
        "geometry": {"$ref": "#/$defs/geometry"},
        "axis": {"enum": list(AXES)},
        "bands": {"type": "array", "minItems": 1, "items": {"$ref": "#/$defs/band"}},
        "size": {
            "type": "array",
            "items": {"type": "number", "exclusiveMinimum": 0, "maximum": SIZE_LIMIT},
            "minItems": 2,
            "maxItems": 2,
        },
        "point": {
            "type": "array",
            "items": {"type": "number", "minimum": -ANCHOR_LIMIT, "maximum": ANCHOR_LIMIT},
            "minItems": 2,
            "maxItems": 2,
        },
    }

    def obj(keys: dict[str, tuple[str, bool, str]]) -> dict:
        return {
            "type": "object",
            "additionalProperties": False,
            "required": [k for k, (_, req, _) in keys.items() if req],
            "properties": {
                k: {**kinds[kind], "description": desc} for k, (kind, _, desc) in keys.items()
            },
        }

    schema = {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "vislandmark target information file",
        **obj(TOP_KEYS),
    }
    schema["$defs"] = {name: obj(keys) for name, keys in SCHEMA.items() if name != "target"}
    return schema


class _Reader:
    """Validation of one file's mapping, raising :class:`TargetFileError` with the key path."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, key: str, expected: str) -> None:
        where = f"{self.source}: {key}: " if key else f"{self.source}: "
        raise TargetFileError(f"{where}expected {expected}")

    def keys(self, data: dict, allowed: dict[str, tuple[str, bool, str]], where: str) -> None:
        prefix = f"{where}." if where else ""
        for key in data:
            if key not in allowed:
                self.fail(f"{prefix}{key}", "no such key; allowed here: " + ", ".join(allowed))
        for key, (_, required, desc) in allowed.items():
            if required and key not in data:
                self.fail(f"{prefix}{key}", f"this key ({desc}); it is missing")

    def string(self, value: Any, key: str) -> str:
        if not isinstance(value, str):
            self.fail(key, f"a string, got {value!r}")
        return value

    def number(self, value: Any, key: str, low: float = 0.0) -> float:
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or not math.isfinite(value)
        ):
            self.fail(key, f"a number, got {value!r}")
        if value < low:
            self.fail(key, f"a number >= {low:g}, got {value!r}")
        return float(value)

    def integer(self, value: Any, key: str, low: int = 1) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(key, f"an integer, got {value!r}")
        if value < low:
            self.fail(key, f"an integer >= {low}, got {value!r}")
        return value

    def range(self, value: Any, key: str) -> tuple[float, float]:
        name = key.rsplit(".", 1)[-1]
        low, high = RANGE_LIMITS[name]
        if not isinstance(value, list) or len(value) != 2:
            self.fail(key, f"a range [min, max], got {value!r}")
        for v in value:
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                self.fail(key, f"a range [min, max] of numbers, got {value!r}")
        if value[0] > value[1]:
            self.fail(key, f"a range [min, max] with min <= max, got {value!r}")
        if value[0] < low or value[1] > high:
            self.fail(key, f"a range within [{low:g}, {high:g}], got {value!r}")
        return float(value[0]), float(value[1])

    def point(self, value: Any, key: str) -> tuple[float, float]:
        if (
            not isinstance(value, list)
            or len(value) != 2
            or any(
                isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)
                for v in value
            )
        ):
            self.fail(key, f"a point [fx, fy] of two numbers, got {value!r}")
        if any(abs(v) > ANCHOR_LIMIT for v in value):
            self.fail(key, f"fractions within [-{ANCHOR_LIMIT:g}, {ANCHOR_LIMIT:g}], got {value!r}")
        return float(value[0]), float(value[1])

    def size(self, value: Any, key: str) -> tuple[float, float]:
        if not isinstance(value, list) or len(value) != 2 or not all(_finite(v) for v in value):
            self.fail(key, f"[width, height] of two numbers, metres, got {value!r}")
        if not all(0 < v <= SIZE_LIMIT for v in value):
            self.fail(key, f"[width, height] within (0, {SIZE_LIMIT:g}] metres, got {value!r}")
        return float(value[0]), float(value[1])

    def choice(self, value: Any, key: str, choices: dict[str, int]) -> int:
        if not isinstance(value, str) or value not in choices:
            self.fail(key, " or ".join(choices) + f", got {value!r}")
        return choices[value]

    def identifiers(self, value: Any, key: str, *, vertical: bool) -> tuple[Identifier, ...]:
        if isinstance(value, list):
            if not value:
                self.fail(key, "an identifier or a non-empty list of identifiers")
            return tuple(
                self.identifier(v, f"{key}[{i}]", vertical=vertical) for i, v in enumerate(value)
            )
        return (self.identifier(value, key, vertical=vertical),)

    def identifier(self, value: Any, key: str, *, vertical: bool) -> Identifier:
        if not isinstance(value, dict):
            self.fail(key, f"an identifier (a mapping with 'edges'), got {value!r}")
        self.keys(value, IDENTIFIER_KEYS, key)
        for only in ("margin", "min_share"):
            if only in value and not vertical:
                self.fail(f"{key}.{only}", "no such key on a horizontal identifier (vertical only)")
        edges = value["edges"]
        if not isinstance(edges, list) or not 2 <= len(edges) <= MAX_EDGES:
            self.fail(f"{key}.edges", f"a list of 2 to {MAX_EDGES} edges, got {edges!r}")
        specs = tuple(self.edge(e, f"{key}.edges[{i}]", i) for i, e in enumerate(edges))
        return Identifier(
            edges=specs,
            step=self.integer(value.get("step", 1), f"{key}.step"),
            min_lines=self.integer(
                value.get("min_lines", 3 if vertical else 4), f"{key}.min_lines"
            ),
            exclusive=self._bool(value.get("exclusive", False), f"{key}.exclusive"),
            margin=self.number(value.get("margin", 0.5), f"{key}.margin"),
            min_share=self.number(value.get("min_share", 0.0), f"{key}.min_share"),
        )

    def bands(self, value: Any, key: str) -> tuple[Band, ...]:
        if not isinstance(value, list) or not value:
            self.fail(key, f"a non-empty list of bands, got {value!r}")
        out = []
        for i, band in enumerate(value):
            where = f"{key}[{i}]"
            if not isinstance(band, dict):
                self.fail(where, f"a band (a mapping with 'axis' and 'edges'), got {band!r}")
            self.keys(band, BAND_KEYS, where)
            if band["axis"] not in AXES:
                self.fail(f"{where}.axis", f"rows or cols, got {band['axis']!r}")
            identifier = {k: v for k, v in band.items() if k not in ("axis", "clear")}
            out.append(
                Band(
                    band["axis"],
                    self.identifier(identifier, where, vertical=True),
                    self.number(band.get("clear", 0.25), f"{where}.clear"),
                )
            )
        return tuple(out)

    def _bool(self, value: Any, key: str) -> bool:
        if not isinstance(value, bool):
            self.fail(key, f"true or false, got {value!r}")
        return value

    def edge(self, value: Any, key: str, index: int) -> EdgeSpec:
        if not isinstance(value, dict):
            self.fail(key, f"an edge (a mapping), got {value!r}")
        allowed = PRIMARY_KEYS if index == 0 else SECOND_KEYS if index == 1 else LATER_KEYS
        for k in value:
            if k not in allowed:
                role = (
                    "the primary edge"
                    if index == 0
                    else "the second edge"
                    if index == 1
                    else "a third or later edge"
                )
                hint = {
                    "distance": " ('distance' is for the second edge only)",
                    "ratio": " ('ratio' is for the third and later edges)",
                    "slack": " ('slack' goes with 'ratio')",
                }.get(k, "")
                self.fail(
                    f"{key}.{k}", f"no such key on {role}{hint}; allowed: " + ", ".join(allowed)
                )
        self.keys(value, allowed, key)
        spec = {
            "direction": self.choice(value["direction"], f"{key}.direction", DIRECTIONS),
            "contrast": self.range(value["contrast"], f"{key}.contrast"),
        }
        if index >= 1:
            spec["side"] = self.choice(value["side"], f"{key}.side", SIDES)
            if "level" in value:
                spec["level"] = self.range(value["level"], f"{key}.level")
        if index == 1:
            spec["distance"] = self.range(value["distance"], f"{key}.distance")
            if spec["distance"][1] < 1:
                self.fail(f"{key}.distance", "a range reaching at least 1 pixel")
        if index >= 2:
            spec["ratio"] = self.range(value["ratio"], f"{key}.ratio")
            spec["slack"] = self.number(value.get("slack", 0.0), f"{key}.slack")
        return EdgeSpec(**spec)


def _finite(value: Any) -> bool:
    """Whether ``value`` is a finite int or float (not a bool)."""
    return not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(value)
