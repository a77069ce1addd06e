"""The workers of a batch: a process pool, this process, or a Dask cluster.

:class:`Executor` gives ``submit(name) -> Future`` over a ``concurrent.futures``
``ProcessPoolExecutor`` whose initializer builds the recognizer once per process (``spawn``),
over this process (``workers=1``), or over a Dask cluster (the ``dask`` extra), to which the
recognizer is sent once; the workers must see the image paths. :func:`recognize_file` is what
each runs: one image file to its JSON line.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import signal
import time
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass

from ..extraction.logtable import LogTable
from ..recognition.recognizer import Recognizer
from ..sources import MAX_PIXELS, ImageFileError, read_image
from ..targets import builtin_targets, resolve_target


@dataclass(frozen=True)
class RecognizerSpec:
    """How to build the recognizer: what the command line's target options say.

    Attributes
    ----------
    targets : tuple of str
        Built-in target names or target files; empty: every built-in target.
    table : str or None
        A log table file (YAML); None: the thesis's (Appendix C).
    threshold : int
        Differential threshold, log levels (thesis 40).
    min_contrast : float
        Smallest edge contrast kept, log levels.
    """

    targets: tuple[str, ...] = ()
    table: str | None = None
    threshold: int = 40
    min_contrast: float = 20

    def __post_init__(self) -> None:
        if isinstance(self.targets, str):
            raise TypeError("The parameter `targets` must be a sequence of names or files")
        targets = tuple(_absolute_if_file(str(t)) for t in self.targets)
        object.__setattr__(self, "targets", targets)
        if self.table is not None:
            object.__setattr__(self, "table", os.path.abspath(os.fspath(self.table)))

    def build(self) -> Recognizer:
        """The recognizer (raises ``ValueError`` naming a bad target or table file)."""
        targets = [resolve_target(t) for t in self.targets] if self.targets else builtin_targets()
        table = LogTable.load(self.table) if self.table else LogTable.thesis()
        return Recognizer(
            targets, table=table, threshold=self.threshold, min_contrast=self.min_contrast
        )


_WORKER_RECOGNIZER: Recognizer | None = None


def _init_worker(spec: RecognizerSpec | None, recognizer: Recognizer | None) -> None:
    global _WORKER_RECOGNIZER
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C
    try:
        import cv2

        cv2.setNumThreads(1)
    except ImportError:  # pragma: no cover
        pass
    _WORKER_RECOGNIZER = spec.build() if spec is not None else recognizer


def recognize_file(
    name: str,
    recognizer: Recognizer | None = None,
    path: str | None = None,
    max_pixels: int = MAX_PIXELS,
) -> tuple[str, list[str], str | None]:
    """Recognise one image file: (JSON line, detected target names, error message or None).

    ``name`` is what the line reports as ``"image"``; ``path`` (default ``name``) is read,
    refused when it declares more than ``max_pixels``. Without ``recognizer``, the worker's
    (built by the pool's initializer) is used.
    """
    recognizer = recognizer if recognizer is not None else _WORKER_RECOGNIZER
    try:
        frame = read_image(path or name, bits=recognizer.table.bits, max_pixels=max_pixels)
        start = time.perf_counter()
        result = recognizer.recognize(frame)
        elapsed = (time.perf_counter() - start) * 1000.0
    except (ValueError, TypeError) as exc:
        message = f"{name}: {exc.reason}" if isinstance(exc, ImageFileError) else f"{name}: {exc}"
        return json.dumps({"image": name, "error": message}), [], message
    line = json.dumps(result.to_json(name, elapsed))
    return line, [d.target for d in result.detections], None


class Executor:
    """A ``submit(name) -> Future`` over a process pool, this process, or a Dask client."""

    def __init__(self, spec, recognizer, workers: int, dask, max_pixels: int = MAX_PIXELS) -> None:
        self.spec, self.recognizer, self.workers, self.dask = spec, recognizer, workers, dask
        self.max_pixels = max_pixels
        self._pool = self._client = self._own_client = None

    def __enter__(self) -> Callable[[str], Future]:
        if self.dask is not None:
            return self._enter_dask()
        if self.workers == 1:
            return self._local
        self._pool = ProcessPoolExecutor(
            max_workers=self.workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_init_worker,
            initargs=(self.spec, None if self.spec is not None else self.recognizer),
        )
        return lambda name: self._pool.submit(
            recognize_file, name, None, os.path.abspath(name), self.max_pixels
        )

    def _local(self, name: str) -> Future:
        future: Future = Future()
        future.set_result(recognize_file(name, self.recognizer, max_pixels=self.max_pixels))
        return future

    def _enter_dask(self):
        try:
            from distributed import Client
        except ImportError:
            raise ImportError(
                "running on a Dask cluster needs dask[distributed]: pip install 'vislandmark[dask]'"
            ) from None
        if isinstance(self.dask, Client):
            self._client = self.dask
        else:
            try:
                self._client = self._own_client = Client(self.dask, timeout=10)
            except (OSError, TimeoutError) as exc:
                raise OSError(f"Dask scheduler {self.dask}: cannot connect ({exc})") from None
        shared = self._client.scatter(self.recognizer, broadcast=True)
        client = self._client
        return lambda name: client.submit(
            recognize_file, name, shared, os.path.abspath(name), self.max_pixels, pure=False
        )

    def __exit__(self, *exc) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
        if self._own_client is not None:
            self._own_client.close()


def _absolute_if_file(name: str) -> str:
    if name.endswith((".yaml", ".yml")) or os.path.exists(name):
        return os.path.abspath(name)
    return name
