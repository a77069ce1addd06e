"""Which code runs the sparse stages: NumPy, or the compiled kernels beside each stage.

Each stage package keeps its kernels in a ``_kernels`` module (``extraction._kernels``,
``matching._kernels``, ``recognition._kernels``), imported only through :func:`kernels`, so that
``import vislandmark`` does not load Numba.

``engine`` arguments across the package take ``"auto"`` (the kernels when Numba is installed,
``pip install 'vislandmark[fast]'``, else NumPy), ``"numpy"`` or ``"numba"``. Both give the
same results; the kernels are several times faster on a frame. The environment variable
``VISLANDMARK_ENGINE`` (``numpy`` or ``numba``) sets what ``"auto"`` means, for the command
line and for code that does not choose.

The first process after installing compiles the kernels (30-60 s on two cores): one line on
stderr says so as soon as Numba has had to compile the first, and another how long it took.
Later processes load each kernel from Numba's cache as it is first called (about 0.2 s for
the first, a few milliseconds for each further one), and say nothing.

Loading the kernels costs more than they save on a few frames: :func:`engine_for` gives NumPy
for a job known to be smaller than :data:`KERNELS_PAY_AFTER` frames when no engine is chosen.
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
KERNELS_PAY_AFTER = 100
"""Frames after which the kernels have repaid loading them: importing Numba and reading the
kernels of a frame from its cache take about 0.6 s, against about 6 ms saved on each 512 x 480
frame (8 ms with NumPy, 2 ms with the kernels)."""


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


def engine_for(frames: int | None, engine: str = "auto") -> str:
    """The engine for a job of ``frames`` frames (None: not known, or a stream): ``engine``,
    unless it is ``"auto"``, ``VISLANDMARK_ENGINE`` chooses nothing and the job is known to be
    smaller than :data:`KERNELS_PAY_AFTER` frames; then ``"numpy"``, which answers before the
    kernels would have loaded. Does not import Numba."""
    if engine != "auto" or os.environ.get(ENVIRONMENT, "").strip() not in ("", "auto"):
        return engine
    return "numpy" if frames is not None and frames < KERNELS_PAY_AFTER else engine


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


def warm_up(engine: str, probe: Callable[[], None], load: Callable[[], None]) -> None:
    """Once a process when ``engine`` is ``"numba"``: run ``probe``, which calls a kernel the
    first frame needs anyway; when Numba had to compile it (the first run after installing, or
    a changed kernel), run ``load`` too, which calls every kernel a caller needs, so that all
    of them compile before the first frame, and say on stderr how long it took. From the cache
    nothing more is loaded here: each kernel loads as it is first called."""
    if engine != "numba" or load in _warmed:
        return
    _warmed.add(load)
    watch = _compile_watch()
    before, start = watch.compiles, time.perf_counter()
    try:
        probe()
        if watch.compiles > before:
            _say("compiling the kernels, once after installing (30-60 s); later runs load them")
            load()
    except BaseException:
        _warmed.discard(load)
        raise
    if watch.compiles > before:
        _say(f"kernels compiled in {time.perf_counter() - start:.1f} s and cached")


class _CompileWatch:
    """A listener of Numba's ``numba:compile`` event, which Numba sends when it compiles (a
    cache miss): counts the compilations of this package's kernels."""

    def __init__(self) -> None:
        self.compiles = 0
        self._lock = threading.Lock()

    def notify(self, event) -> None:
        if not event.is_start:
            return
        dispatcher = event.data.get("dispatcher") if isinstance(event.data, dict) else None
        module = getattr(getattr(dispatcher, "py_func", None), "__module__", None) or ""
        if module.startswith(f"{__package__}."):
            with self._lock:
                self.compiles += 1

    def on_start(self, event) -> None:
        self.notify(event)

    def on_end(self, event) -> None:
        pass


@functools.cache
def _compile_watch() -> _CompileWatch:
    """The process's :class:`_CompileWatch`, registered with Numba's event API once."""
    from numba.core import event

    event.Listener.register(_CompileWatch)
    watch = _CompileWatch()
    event.register("numba:compile", watch)
    return watch


def _say(message: str) -> None:
    sys.stderr.write(f"vislandmark: {message}\n")
    sys.stderr.flush()
