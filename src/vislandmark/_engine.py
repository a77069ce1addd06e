"""Which code runs the sparse stages: NumPy, or the compiled kernels beside each stage.

Each stage package keeps its kernels in a ``_kernels`` module (``extraction._kernels``,
``matching._kernels``, ``recognition._kernels``), imported only through :func:`kernels`, so that
``import vislandmark`` does not load Numba.

``engine`` arguments across the package take ``"auto"`` (the kernels when Numba is installed,
``pip install 'vislandmark[fast]'``, else NumPy), ``"numpy"`` or ``"numba"``. Both give the
same results; the kernels are several times faster on a frame. The environment variable
``VISLANDMARK_ENGINE`` (``numpy`` or ``numba``) sets what ``"auto"`` means, for the command
line and for code that does not choose.

The first process after installing compiles the kernels (about 20 s on two cores); later ones
load them from Numba's cache (about 0.2 s). When loading takes longer than
:data:`COMPILE_NOTICE_AFTER`, one line on stderr says so, and another how long it took.
"""

from __future__ import annotations

import functools
import importlib
import importlib.util
import os
import sys
import threading
import time
import warnings
from collections.abc import Callable
from types import ModuleType

ENGINES = ("auto", "numpy", "numba")
ENVIRONMENT = "VISLANDMARK_ENGINE"
COMPILE_NOTICE_AFTER = 1.0
"""Seconds of loading the kernels after which stderr says that they are being compiled."""


@functools.cache
def numba_problem() -> str | None:
    """None when Numba can be imported; otherwise why not (not installed, or the error its
    import raised). Imports Numba on the first call."""
    if importlib.util.find_spec("numba") is None:
        return "Numba is not installed"
    try:
        import numba  # noqa: F401
    except Exception as exc:  # a broken install can raise anything on import
        return f"Numba is installed but does not import ({type(exc).__name__}: {exc})"
    return None


def available() -> bool:
    """Whether the compiled kernels can run here."""
    return numba_problem() is None


def resolve_engine(engine: str) -> str:
    """``"numpy"`` or ``"numba"`` for an ``engine`` argument.

    ``"auto"`` is what ``VISLANDMARK_ENGINE`` says, or else the kernels when Numba imports and
    NumPy when it is not installed; when it is installed but does not import, NumPy with a
    ``RuntimeWarning`` saying why.

    Raises
    ------
    ValueError
        For an unknown engine name, in the argument or in ``VISLANDMARK_ENGINE``.
    ImportError
        For ``"numba"`` (asked for, or set by ``VISLANDMARK_ENGINE``) when Numba cannot be
        imported.
    """
    if not isinstance(engine, str) or engine not in ENGINES:
        allowed = ", ".join(repr(e) for e in ENGINES)
        raise ValueError(f"The parameter `engine` must be one of {allowed}, got {engine!r}")
    if engine == "auto":
        chosen = os.environ.get(ENVIRONMENT, "").strip()
        if chosen not in ("", *ENGINES):
            raise ValueError(
                f"The environment variable {ENVIRONMENT}={chosen!r} must be auto, numpy or numba"
            )
        if chosen in ("", "auto"):
            problem = numba_problem()
            if problem is not None and problem != "Numba is not installed":
                _warn_once(f"{problem}; the NumPy code runs instead")
            return "numpy" if problem else "numba"
        engine = chosen
    problem = numba_problem() if engine == "numba" else None
    if problem is not None:
        raise ImportError(
            f"engine='numba' needs Numba, and {problem[0].lower()}{problem[1:]}: "
            "pip install 'vislandmark[fast]' (or use engine='numpy')"
        )
    return engine


@functools.cache
def _warn_once(message: str) -> None:
    warnings.warn(message, RuntimeWarning, stacklevel=3)


@functools.cache
def kernels(stage: str) -> ModuleType:
    """The compiled kernels of one stage package (``"extraction"``, ``"matching"`` or
    ``"recognition"``), each compiled or loaded from Numba's cache as it is first called."""
    return importlib.import_module(f"{__package__}.{stage}._kernels")


def jit(fn):
    """``fn`` compiled by Numba (no Python objects, the GIL released), cached on disk beside its
    module or in Numba's user cache; compiled on every start when no cache is writable."""
    import numba

    try:
        return numba.njit(cache=True, nogil=True)(fn)
    except RuntimeError:  # no writable cache location
        return numba.njit(nogil=True)(fn)


_warmed: set[Callable[[], None]] = set()


def warm_up(engine: str, load: Callable[[], None]) -> None:
    """Run ``load`` once a process when ``engine`` is ``"numba"``: it calls every kernel a
    caller needs, so that compiling or loading them from the cache falls before the first
    frame. ``load`` may itself reach this call again (it returns at once then)."""
    if engine != "numba" or load in _warmed:
        return
    _warmed.add(load)
    said = threading.Event()

    def announce() -> None:
        said.set()
        _say("compiling the kernels, once after installing (about 20 s); later runs load them")

    timer = threading.Timer(COMPILE_NOTICE_AFTER, announce)
    timer.daemon = True
    start = time.perf_counter()
    timer.start()
    try:
        load()
    except BaseException:
        _warmed.discard(load)
        raise
    finally:
        timer.cancel()
    if said.is_set():
        _say(f"kernels compiled in {time.perf_counter() - start:.1f} s and cached")


def _say(message: str) -> None:
    sys.stderr.write(f"vislandmark: {message}\n")
    sys.stderr.flush()
