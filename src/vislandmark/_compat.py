"""Old import paths that still work, each with a ``DeprecationWarning`` naming the new one.

The package was laid out by pipeline stage in version 0.2: ``vislandmark.localize`` became
:mod:`vislandmark.pose`, ``vislandmark.recognizer`` :mod:`vislandmark.recognition`, and so on
(:data:`MOVED_MODULES`). Helpers that were exported from the top-level package and no longer are
(:data:`MOVED_NAMES`) stay reachable there, with the same warning.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys
import types
import warnings

MOVED_MODULES = {
    "vislandmark.logtable": "vislandmark.extraction.logtable",
    "vislandmark.gradient": "vislandmark.extraction.gradient",
    "vislandmark.edgepick": "vislandmark.extraction.edgepick",
    "vislandmark.contrast": "vislandmark.extraction.contrast",
    "vislandmark.edges": "vislandmark.extraction.edges",
    "vislandmark.recognizer": "vislandmark.recognition",
    "vislandmark.camera": "vislandmark.pose.camera",
    "vislandmark.localize": "vislandmark.pose",
    "vislandmark.capture": "vislandmark.sources",
    "vislandmark.calibrate": "vislandmark.calibration",
    "vislandmark.teach.writing": "vislandmark.targets",
}
"""Old module path -> the module that holds its names now."""

MOVED_NAMES: dict[str, str] = {}
"""Name once exported by ``vislandmark`` -> the module that exports it now."""


def warn_moved(old: str, new: str, stacklevel: int = 3) -> None:
    """Warn that ``old`` is deprecated in favour of ``new``."""
    warnings.warn(
        f"{old} is deprecated; use {new}",
        DeprecationWarning,
        stacklevel=stacklevel,
    )


class _Alias(importlib.abc.Loader):
    def __init__(self, target: str) -> None:
        self.target = target

    def create_module(self, spec):
        return None

    def exec_module(self, module: types.ModuleType) -> None:
        target = importlib.import_module(self.target)
        module.__doc__ = f"Deprecated alias of :mod:`{self.target}`."
        module.__all__ = list(getattr(target, "__all__", ()))

        def __getattr__(name: str):
            return getattr(target, name)

        def __dir__():
            return dir(target)

        module.__getattr__ = __getattr__
        module.__dir__ = __dir__


class _MovedFinder(importlib.abc.MetaPathFinder):
    def find_spec(self, fullname, path, target=None):
        new = MOVED_MODULES.get(fullname)
        if new is None:
            return None
        warn_moved(f"the module {fullname}", new, stacklevel=4)
        return importlib.util.spec_from_loader(fullname, _Alias(new))


def install() -> None:
    """Make the old module paths importable (idempotent)."""
    if not any(isinstance(f, _MovedFinder) for f in sys.meta_path):
        sys.meta_path.append(_MovedFinder())
