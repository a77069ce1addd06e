"""Reading the project's small YAML files (tables, targets, maps, intrinsics) safely.

A file is refused, with its path and the problem, before it is turned into Python objects when it
is larger than a size cap, nests deeper than :data:`MAX_DEPTH` or expands, through anchors and
aliases, to more than :data:`MAX_NODES` values (a "billion laughs" file: PyYAML shares aliased
objects, so loading is quick, but any walk over the result, even printing it, would not end).
Duplicate keys in a mapping are refused too: a hand-edited file that says ``name`` twice would
otherwise silently mean the last one.
"""

from __future__ import annotations

from pathlib import Path

import yaml

DEFAULT_MAX_BYTES = 1_000_000
MAX_DEPTH = 32
"""Deepest nesting of lists and mappings accepted; the project's files nest at most 6 deep."""
MAX_NODES = 200_000
"""Most values (scalars, lists, mappings) a file may hold once its aliases are expanded."""

_BaseLoader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def read_text_file(
    path: str | Path, *, max_bytes: int = DEFAULT_MAX_BYTES, kind: str = "a text file"
) -> str:
    """Read a small UTF-8 text file, refusing what is not one, with a size cap.

    Raises
    ------
    ValueError
        The file is missing, a directory (``kind`` says what was expected), unreadable, not
        UTF-8, or larger than ``max_bytes``. The message starts with the path.
    """
    path = Path(path)
    try:
        if path.is_dir():
            raise ValueError(f"{path}: is a directory, expected {kind}")
        size = path.stat().st_size
    except FileNotFoundError:
        raise ValueError(f"{path}: no such file") from None
    except PermissionError:
        raise ValueError(f"{path}: permission denied") from None
    except OSError as exc:
        raise ValueError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    if size > max_bytes:
        raise ValueError(f"{path}: {size} bytes is too large (at most {max_bytes})")
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ValueError(f"{path}: no such file") from None
    except PermissionError:
        raise ValueError(f"{path}: permission denied") from None
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not a UTF-8 text file") from None
    except OSError as exc:
        raise ValueError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    if len(text) > max_bytes:
        raise ValueError(f"{path}: {len(text)} characters is too large (at most {max_bytes})")
    return text


def read_yaml_mapping(path: str | Path, *, max_bytes: int = DEFAULT_MAX_BYTES) -> dict:
    """Read a YAML file that must hold a mapping, with ``yaml.safe_load`` and a size cap.

    Parameters
    ----------
    path : str or Path
        The file.
    max_bytes : int
        Largest file accepted, bytes.

    Returns
    -------
    dict
        The file's top-level mapping.

    Raises
    ------
    ValueError
        The file is missing, a directory, unreadable, larger than ``max_bytes``, not valid
        YAML, nested deeper than :data:`MAX_DEPTH`, expanding to more than :data:`MAX_NODES`
        values, holding a key twice in one mapping, empty (or only comments), or not a
        mapping. The message starts with the path.
    """
    path = Path(path)
    text = read_text_file(path, max_bytes=max_bytes, kind="a YAML file")
    try:
        _check_shape(text, path)
        data = yaml.load(text, Loader=_StrictLoader)
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: not valid YAML ({_describe(exc)})") from None
    except RecursionError:
        raise ValueError(f"{path}: nested too deeply") from None
    if data is None:
        raise ValueError(
            f"{path}: the file is empty (no YAML in it, or only comments); expected a mapping "
            "of keys"
        )
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a mapping of keys, got {type(data).__name__}")
    return data


def _check_shape(text: str, path: Path) -> None:
    """Refuse deep nesting and alias expansion from the event stream, before any object exists.

    Each open list or mapping counts the values below it; an anchored node records its count,
    and an alias adds the count of the node it names, so the total is the size of the fully
    expanded document.
    """
    open_nodes: list[list] = []  # [anchor, values so far]
    anchored: dict[str, int] = {}
    total = 0
    for event in yaml.parse(text, Loader=_BaseLoader):
        if isinstance(event, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
            open_nodes.append([event.anchor, 1])
            if len(open_nodes) > MAX_DEPTH:
                raise ValueError(
                    f"{path}: nested too deeply (more than {MAX_DEPTH} levels of lists or "
                    f"mappings, line {event.start_mark.line + 1})"
                )
            continue
        if isinstance(event, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
            anchor, count = open_nodes.pop()
        elif isinstance(event, yaml.ScalarEvent):
            anchor, count = event.anchor, 1
        elif isinstance(event, yaml.AliasEvent):
            anchor, count = None, anchored.get(event.anchor, 1)
        else:
            continue
        if anchor is not None:
            anchored[anchor] = count
        if open_nodes:
            open_nodes[-1][1] += count
            count = open_nodes[-1][1]
        else:
            total += count
            count = total
        if count > MAX_NODES:
            raise ValueError(
                f"{path}: expands to more than {MAX_NODES} values through anchors and aliases "
                f"(line {event.start_mark.line + 1}); write the values out instead"
            )


class _StrictLoader(_BaseLoader):
    """The safe loader, refusing a key given twice in one mapping."""

    def construct_mapping(self, node, deep=False):  # noqa: D102
        seen: set = set()
        for key_node, _ in node.value:
            if isinstance(key_node, yaml.ScalarNode):
                key = (key_node.tag, key_node.value)
                if key in seen:
                    raise yaml.constructor.ConstructorError(
                        None,
                        None,
                        f"key {key_node.value!r} appears twice in one mapping",
                        key_node.start_mark,
                    )
                seen.add(key)
        return super().construct_mapping(node, deep=deep)


def _describe(exc: yaml.YAMLError) -> str:
    """One line: the problem and where, without PyYAML's multi-line layout."""
    if isinstance(exc, yaml.reader.ReaderError):
        return f"{exc.reason}, at character {exc.position + 1}"
    problem = getattr(exc, "problem", None)
    mark = getattr(exc, "problem_mark", None)
    if problem is None:
        return " ".join(str(exc).split())
    if mark is None:
        return problem
    return f"{problem}, line {mark.line + 1}, column {mark.column + 1}"
