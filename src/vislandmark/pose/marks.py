"""The map of guide marks: where each mark stands on the floor, and the map file.

Positions are in the floor (world) frame: x, y on the floor, metres; a direction is
counter-clockwise from +x, radians in code and degrees in the file (see ``docs/formats.md``,
*The map file*).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from .._validate import check_int, check_number
from .._yamlfile import read_yaml_mapping

_MAP_KEYS = ("name", "description", "marks")
_MARK_KEYS = ("id", "target", "x", "y", "height", "facing", "std", "seen", "size")


@dataclass(frozen=True)
class Mark:
    """One mapped guide mark.

    Parameters
    ----------
    id : str
        Unique name of this mark on the map.
    target : str
        The target (as the recognizer reports it) that stands here; several marks may share one.
    x, y : float
        Position on the floor, metres, floor frame.
    height : float or None
        Height of the mark's centre above the floor, metres, when known.
    facing : float or None
        Direction the mark's face points, radians counter-clockwise from +x, when known. A mark
        is only visible from the half-plane in front of it.
    std : tuple of two floats, or None
        Standard deviations of ``x`` and ``y``, metres, both positive, when the position is
        known only that well (a surveyed map says so); None for a mark taken as exact.
    seen : int or None
        In how many frames a survey saw the mark, >= 1; None when it was not surveyed.
    size : tuple of two floats, or None
        (width, height), metres, both positive: the physical extent its detections' ``extent``
        spans, overriding its target's ``size``; None: the target's.
    """

    id: str
    target: str
    x: float
    y: float
    height: float | None = None
    facing: float | None = None
    std: tuple[float, float] | None = None
    seen: int | None = None
    size: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.id, str) or not self.id:
            raise TypeError(f"The parameter `id` must be a non-empty string, got {self.id!r}")
        if not isinstance(self.target, str) or not self.target:
            raise TypeError(
                f"The parameter `target` must be a non-empty string, got {self.target!r}"
            )
        object.__setattr__(self, "x", check_number(self.x, "x"))
        object.__setattr__(self, "y", check_number(self.y, "y"))
        if self.height is not None:
            object.__setattr__(self, "height", check_number(self.height, "height"))
        if self.facing is not None:
            object.__setattr__(self, "facing", check_number(self.facing, "facing"))
        if self.std is not None:
            object.__setattr__(self, "std", _check_std(self.std))
        if self.seen is not None:
            object.__setattr__(self, "seen", check_int(self.seen, "seen", low=1))
        if self.size is not None:
            object.__setattr__(self, "size", _check_pair(self.size, "size"))

    @property
    def covariance(self) -> np.ndarray | None:
        """Covariance of (x, y), shape (2, 2), m^2: diagonal, from :attr:`std`; None without it.

        A read-only array; a mark taken as exact (no ``std``) gives None, not zeros.
        """
        if self.std is None:
            return None
        cov = np.diag(np.square(np.asarray(self.std, dtype=float)))
        cov.flags.writeable = False
        return cov

    @property
    def xy(self) -> tuple[float, float]:
        """(x, y), metres."""
        return (self.x, self.y)

    def faces(self, x: float, y: float) -> bool:
        """Whether the floor point (x, y) lies in front of the mark (always True without facing)."""
        if self.facing is None:
            return True
        return (x - self.x) * math.cos(self.facing) + (y - self.y) * math.sin(self.facing) > 0


@dataclass(frozen=True)
class MarkMap:
    """The map of guide marks: where each mark stands on the floor.

    Parameters
    ----------
    marks : sequence of Mark
        The marks; ids must be unique. The same target may stand at several places.
    name, description : str
        Free text.

    Examples
    --------
    >>> m = MarkMap([Mark("A", "plate", 0.0, 3.0), Mark("B", "plate", 2.0, 3.0)])
    >>> [k.id for k in m.of_target("plate")], m.xy.shape
    (['A', 'B'], (2, 2))
    """

    marks: tuple[Mark, ...]
    name: str = ""
    description: str = ""

    def __post_init__(self) -> None:
        marks = tuple(self.marks)
        seen: dict[str, int] = {}
        for i, mark in enumerate(marks):
            if not isinstance(mark, Mark):
                raise TypeError(f"The parameter `marks[{i}]` must be a Mark, got {mark!r}")
            if mark.id in seen:
                raise ValueError(
                    f"The parameter `marks[{i}]` repeats the id {mark.id!r} "
                    f"of marks[{seen[mark.id]}]"
                )
            seen[mark.id] = i
        object.__setattr__(self, "marks", marks)
        for key in ("name", "description"):
            if not isinstance(getattr(self, key), str):
                raise TypeError(
                    f"The parameter `{key}` must be a string, got {getattr(self, key)!r}"
                )

    @classmethod
    def load(cls, path: str | Path) -> MarkMap:
        """Read a map file (see ``docs/formats.md``, *The map file*).

        The file holds ``marks:``, a list of mappings with keys ``id`` (string or integer),
        ``target`` (string), ``x``, ``y`` (metres), optional ``height`` (metres), ``facing``
        (degrees counter-clockwise from +x), ``std`` (``[sx, sy]``, metres, positive) and
        ``seen`` (frames, an integer >= 1); and optional ``name``, ``description``.

        Raises
        ------
        ValueError
            The file cannot be read, or a key is missing, unknown, of the wrong type, or an id is
            repeated; the message names the file and the key, e.g. ``marks[2].x``.
        """
        data = read_yaml_mapping(path)
        for key in data:
            if key not in _MAP_KEYS:
                raise ValueError(f"{path}: unknown key `{key}` (allowed: {', '.join(_MAP_KEYS)})")
        for key in ("name", "description"):
            if key in data and not isinstance(data[key], str):
                raise ValueError(f"{path}: key `{key}` must be a string, got {data[key]!r}")
        if "marks" not in data:
            raise ValueError(f"{path}: missing key `marks`")
        entries = data["marks"]
        if not isinstance(entries, list) or not entries:
            raise ValueError(f"{path}: key `marks` must be a non-empty list, got {entries!r}")
        marks = []
        seen: dict[str, int] = {}
        for i, entry in enumerate(entries):
            mark = _mark_from_file(path, i, entry)
            if mark.id in seen:
                raise ValueError(
                    f"{path}: key `marks[{i}].id` repeats the id {mark.id!r} "
                    f"of marks[{seen[mark.id]}]"
                )
            seen[mark.id] = i
            marks.append(mark)
        return cls(tuple(marks), data.get("name", ""), data.get("description", ""))

    def to_dict(self) -> dict:
        """The map as the mapping a map file holds (see ``docs/formats.md``, *The map file*).

        ``name`` and ``description`` are left out when empty, ``height``, ``facing``, ``std``
        and ``seen`` when None. ``facing`` is in degrees: the shortest decimal that converts
        back to the same radians, so a facing read from a file (180, -179.9) is written as it
        was. A facing in radians that no number of degrees converts to exactly is written as
        the nearest one.
        """
        data: dict = {}
        if self.name:
            data["name"] = self.name
        if self.description:
            data["description"] = self.description
        data["marks"] = [_mark_to_file(mark) for mark in self.marks]
        return data

    def save(self, path: str | Path) -> None:
        """Write the map file that :meth:`load` reads back as an equal map.

        See ``docs/formats.md``, *The map file*, and :meth:`to_dict` for the facing in degrees.
        The map must hold at least one mark, as the file must.

        Raises
        ------
        ValueError
            The map has no marks, or the file cannot be written; the message names the file.
        """
        if not self.marks:
            raise ValueError(f"{path}: a map file must hold at least one mark, the map has none")
        text = yaml.safe_dump(self.to_dict(), sort_keys=False, allow_unicode=True)
        try:
            Path(path).write_text(text, encoding="utf-8")
        except OSError as exc:
            raise ValueError(f"{path}: cannot be written ({exc.strerror or exc})") from None

    def __len__(self) -> int:
        return len(self.marks)

    def __iter__(self):
        return iter(self.marks)

    def __getitem__(self, index: int) -> Mark:
        return self.marks[index]

    def get(self, mark_id: str) -> Mark:
        """The mark with this id; ``KeyError`` if there is none."""
        for mark in self.marks:
            if mark.id == mark_id:
                return mark
        raise KeyError(mark_id)

    def of_target(self, target: str) -> tuple[Mark, ...]:
        """The marks where this target stands, in map order."""
        return tuple(m for m in self.marks if m.target == target)

    @property
    def xy(self) -> np.ndarray:
        """Mark positions, shape (N, 2), metres."""
        return np.array([m.xy for m in self.marks], dtype=float).reshape(-1, 2)


def _mark_to_file(mark: Mark) -> dict:
    """One entry of the file's ``marks`` list."""
    entry: dict = {"id": mark.id, "target": mark.target, "x": mark.x, "y": mark.y}
    if mark.height is not None:
        entry["height"] = mark.height
    if mark.facing is not None:
        entry["facing"] = _degrees(mark.facing)
    if mark.std is not None:
        entry["std"] = list(mark.std)
    if mark.seen is not None:
        entry["seen"] = mark.seen
    if mark.size is not None:
        entry["size"] = list(mark.size)
    return entry


def _check_std(std) -> tuple[float, float]:
    """``std`` as (sx, sy), metres, checked to be two positive finite numbers."""
    sx, sy = _check_pair(std, "std", "; leave it out for a mark taken as exact")
    return (sx, sy)


def _check_pair(value, name: str, hint: str = "") -> tuple[float, float]:
    """``value`` as two positive finite numbers (metres), the parameter ``name`` checked."""
    try:
        values = tuple(value)
    except TypeError:
        values = None
    if values is None or len(values) != 2 or any(isinstance(v, str) for v in values):
        raise ValueError(f"The parameter `{name}` must be two numbers (metres), got {value!r}")
    a, b = (check_number(v, name) for v in values)
    if not (a > 0 and b > 0):
        raise ValueError(
            f"The parameter `{name}` must be two positive numbers (metres), got {value!r}{hint}"
        )
    return (a, b)


def _degrees(angle: float) -> float:
    """The shortest decimal number of degrees that ``math.radians`` turns into ``angle``."""
    degrees = math.degrees(angle)
    for digits in range(1, 18):
        candidate = float(f"{degrees:.{digits}g}")
        if math.radians(candidate) == angle:
            return candidate
    return degrees


def _mark_from_file(path, i: int, entry) -> Mark:
    """The mark of entry ``marks[i]`` of the file ``path``, every key checked."""
    where = f"marks[{i}]"
    if not isinstance(entry, dict):
        raise ValueError(f"{path}: key `{where}` must be a mapping, got {entry!r}")
    for key in entry:
        if key not in _MARK_KEYS:
            raise ValueError(
                f"{path}: unknown key `{where}.{key}` (allowed: {', '.join(_MARK_KEYS)})"
            )
    for key in ("id", "target", "x", "y"):
        if key not in entry:
            raise ValueError(f"{path}: missing key `{where}.{key}`")
    mark_id = entry["id"]
    if isinstance(mark_id, bool) or not isinstance(mark_id, (str, int)) or mark_id == "":
        raise ValueError(
            f"{path}: key `{where}.id` must be a non-empty string or an integer, got {mark_id!r}"
        )
    target = entry["target"]
    if not isinstance(target, str) or not target:
        raise ValueError(f"{path}: key `{where}.target` must be a non-empty string, got {target!r}")
    values = {}
    for key, unit in (
        ("x", "metres"),
        ("y", "metres"),
        ("height", "metres"),
        ("facing", "degrees"),
    ):
        if key not in entry or (key in ("height", "facing") and entry[key] is None):
            continue
        value = entry[key]
        if not _finite(value):
            raise ValueError(
                f"{path}: key `{where}.{key}` must be a finite number ({unit}), got {value!r}"
            )
        values[key] = float(value)
    facing = values.get("facing")
    return Mark(
        str(mark_id),
        target,
        values["x"],
        values["y"],
        values.get("height"),
        None if facing is None else math.radians(facing),
        _std_from_file(path, where, entry.get("std")),
        _seen_from_file(path, where, entry.get("seen")),
        _size_from_file(path, where, entry.get("size")),
    )


def _std_from_file(path, where: str, value) -> tuple[float, float] | None:
    """The key ``std`` of one entry: None, or two positive finite numbers (metres)."""
    return _pair_from_file(path, f"{where}.std", value, "[sx, sy]")


def _size_from_file(path, where: str, value) -> tuple[float, float] | None:
    """The key ``size`` of one entry: None, or two positive finite numbers [width, height]
    (metres)."""
    return _pair_from_file(path, f"{where}.size", value, "[width, height]")


def _pair_from_file(path, key: str, value, names: str) -> tuple[float, float] | None:
    """The key ``key``'s ``value``: None, or two positive finite numbers ``names`` (metres)."""
    if value is None:
        return None
    if (
        not isinstance(value, list)
        or len(value) != 2
        or not all(_finite(v) and v > 0 for v in value)
    ):
        raise ValueError(
            f"{path}: key `{key}` must be two positive numbers {names} (metres), got {value!r}"
        )
    return (float(value[0]), float(value[1]))


def _seen_from_file(path, where: str, value) -> int | None:
    """The key ``seen`` of one entry: None, or an integer >= 1 (frames)."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(
            f"{path}: key `{where}.seen` must be an integer >= 1 (frames), got {value!r}"
        )
    return value


def _finite(value) -> bool:
    """Whether ``value`` is a finite int or float (not a bool)."""
    return not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(value)
