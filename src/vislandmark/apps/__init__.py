"""The applications: the library's stages run over many frames, from the sources.

:mod:`~vislandmark.apps.watching`
    :func:`watch`: a source's frames recognised as they come, read ahead in a thread.
:mod:`~vislandmark.apps.batch`
    :func:`run_batch`: every image of a folder, or frame of a bag, into a JSON-lines file, on
    the workers of :mod:`~vislandmark.apps.workers` (a process pool, this process, or a Dask
    cluster), resuming from what the output holds (:mod:`~vislandmark.apps.resume`).

The tracker of a recording (:func:`vislandmark.track`) is an application too. The batch's
names are imported on first use (its process pools and Dask are not needed to watch).
"""

import importlib

from .watching import WatchSummary, watch

LAZY_NAMES = {
    "POOL_START_S": "batch",
    "PROBE_IMAGES": "batch",
    "RESULT_KEYS": "batch",
    "BatchSummary": "batch",
    "pool_size": "batch",
    "run_batch": "batch",
    "scan_output": "resume",
    "RecognizerSpec": "workers",
    "recognize_file": "workers",
}
"""Name -> the module of this package that defines it, imported on first use."""

__all__ = [
    "POOL_START_S",
    "PROBE_IMAGES",
    "RESULT_KEYS",
    "BatchSummary",
    "RecognizerSpec",
    "WatchSummary",
    "pool_size",
    "recognize_file",
    "run_batch",
    "scan_output",
    "watch",
]


def __getattr__(name: str):
    module = LAZY_NAMES.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{module}"), name)


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(LAZY_NAMES))
