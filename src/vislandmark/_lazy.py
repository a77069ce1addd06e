"""A package face whose names are imported on first use (PEP 562), so that importing the
package does not import its heavy modules."""

from __future__ import annotations

import importlib
import sys


def lazy_names(package: str, names: dict[str, str]):
    """The ``__getattr__`` and ``__dir__`` of a package whose ``names`` (name -> the module
    of the package that defines it, a dotted path below the package) load on first use."""

    def __getattr__(name: str):
        module = names.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        return getattr(importlib.import_module(f"{package}.{module}"), name)

    def __dir__() -> list[str]:
        return sorted(set(vars(sys.modules[package])) | set(names))

    return __getattr__, __dir__
