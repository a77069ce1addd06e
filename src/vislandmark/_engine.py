"""Which code runs the sparse stages: NumPy, or the compiled kernels of :mod:`._kernels`.

``engine`` arguments across the package take ``"auto"`` (the kernels when Numba is installed,
``pip install 'vislandmark[fast]'``, else NumPy), ``"numpy"`` or ``"numba"``. Both give the
same results; the kernels are several times faster on a frame. The environment variable
``VISLANDMARK_ENGINE`` (``numpy`` or ``numba``) sets what ``"auto"`` means, for the command
line and for code that does not choose.
"""

from __future__ import annotations

import importlib.util
import os
from types import ModuleType

ENGINES = ("auto", "numpy", "numba")
ENVIRONMENT = "VISLANDMARK_ENGINE"
AVAILABLE = importlib.util.find_spec("numba") is not None


def resolve_engine(engine: str) -> str:
    """``"numpy"`` or ``"numba"`` for an ``engine`` argument.

    Raises
    ------
    ValueError
        For an unknown engine name.
    ImportError
        For ``"numba"`` (asked for, or set by ``VISLANDMARK_ENGINE``) when Numba is not
        installed.
    """
    if not isinstance(engine, str) or engine not in ENGINES:
        allowed = ", ".join(repr(e) for e in ENGINES)
        raise ValueError(f"The parameter `engine` must be one of {allowed}, got {engine!r}")
    if engine == "auto":
        chosen = os.environ.get(ENVIRONMENT, "").strip()
        if not chosen or chosen == "auto":
            return "numba" if AVAILABLE else "numpy"
        if chosen not in ENGINES:
            raise ValueError(
                f"The environment variable {ENVIRONMENT}={chosen!r} must be auto, numpy or numba"
            )
        engine = chosen
    if engine == "numba" and not AVAILABLE:
        raise ImportError(
            "engine='numba' needs Numba: pip install 'vislandmark[fast]' (or use engine='numpy')"
        )
    return engine


_loaded: list[ModuleType] = []


def kernels() -> ModuleType:
    """The compiled kernels (imports Numba on first call)."""
    if not _loaded:
        from . import _kernels

        _loaded.append(_kernels)
    return _loaded[0]
