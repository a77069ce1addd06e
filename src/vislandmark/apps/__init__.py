"""The applications: the library's stages run over many frames, from the sources.

:mod:`~vislandmark.apps.watching`
    :func:`watch`: a source's frames recognised as they come, read ahead in a thread.
:mod:`~vislandmark.apps.batch`
    :func:`run_batch`: every image of a folder, or frame of a bag, into a JSON-lines file, on
    the workers of :mod:`~vislandmark.apps.workers` (a process pool, this process, or a Dask
    cluster), resuming from what the output holds (:mod:`~vislandmark.apps.resume`).

The tracker of a recording (:func:`vislandmark.track`) is an application too.
"""

from .batch import POOL_START_S, PROBE_IMAGES, RESULT_KEYS, BatchSummary, pool_size, run_batch
from .resume import scan_output
from .watching import WatchSummary, watch
from .workers import RecognizerSpec, recognize_file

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
