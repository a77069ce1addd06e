"""Where the built-in target files and calibration tables live.

In an installed wheel they are ``vislandmark/data/targets`` and ``vislandmark/data/calibration``;
in a source checkout (editable install) they are the ``targets/`` and ``calibration/`` folders at
the top of the repository.
"""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent


def data_dir(name: str) -> Path:
    """Return the folder of built-in data files ``name`` ("targets" or "calibration")."""
    for candidate in (_PACKAGE / "data" / name, _PACKAGE.parent.parent / name):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(
        f"the built-in {name!r} folder is missing from the installation (looked in "
        f"{_PACKAGE / 'data' / name} and {_PACKAGE.parent.parent / name}); reinstall vislandmark"
    )
