"""Reading the project's small YAML files (tables, targets, maps, intrinsics) safely."""

from __future__ import annotations

from pathlib import Path

import yaml

DEFAULT_MAX_BYTES = 1_000_000


def read_yaml_mapping(path: str | Path, *, max_bytes: int = DEFAULT_MAX_BYTES) -> dict:
    """Read a YAML file that must hold a mapping, with ``yaml.safe_load`` and a size cap.

    Raises
    ------
    ValueError
        The file is missing, a directory, unreadable, larger than ``max_bytes``, not valid
        YAML, or not a mapping. The message starts with the path.
    """
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"{path}: is a directory, expected a YAML file")
    try:
        size = path.stat().st_size
    except FileNotFoundError:
        raise ValueError(f"{path}: no such file") from None
    except OSError as exc:
        raise ValueError(f"{path}: cannot be read ({exc.strerror})") from None
    if size > max_bytes:
        raise ValueError(f"{path}: {size} bytes is too large (at most {max_bytes})")
    try:
        text = path.read_text(encoding="utf-8")
    except PermissionError:
        raise ValueError(f"{path}: permission denied") from None
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not a UTF-8 text file") from None
    except OSError as exc:
        raise ValueError(f"{path}: cannot be read ({exc.strerror})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        detail = str(exc).replace("\n", " ")
        raise ValueError(f"{path}: not valid YAML ({detail})") from None
    except RecursionError:
        raise ValueError(f"{path}: nested too deeply") from None
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a mapping of keys, got {type(data).__name__}")
    return data
