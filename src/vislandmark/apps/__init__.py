"""The applications: the library's stages run over many frames, from the sources.

:mod:`~vislandmark.apps.watching`
    :func:`watch`: a source's frames recognised as they come, read ahead in a thread.
:mod:`~vislandmark.apps.batch`
    :func:`run_batch`: every image of a folder, or frame of a bag, into a JSON-lines file, on
    the workers of :mod:`~vislandmark.apps.workers` (a process pool, this process, or a Dask
    cluster), resuming from what the output holds (:mod:`~vislandmark.apps.resume`).

:mod:`~vislandmark.apps.track`
    :func:`track`: a recording in, a pose per frame out (the tracker over the recognizer),
    and :func:`write_track`, the track as a bag.
:mod:`~vislandmark.apps.recording`
    :func:`record_drive`: a simulated drive written as a bag.
:mod:`~vislandmark.apps.live`, :mod:`~vislandmark.apps.live_messages`
    :class:`LiveView`: the frames, detections, poses and map served to Foxglove while a
    drive runs, or written as a Foxglove MCAP (the ``live`` extra).
:mod:`~vislandmark.apps.pacing`
    :class:`Pacer`, :func:`paced`: a recording played at its recorded rate.

The batch's names are imported on first use (its process pools and Dask are not needed to
watch), and so are the track's and the recording's (rosbags is not needed to recognise) and
the live view's (foxglove-sdk).
"""

from .._lazy import lazy_names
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
    "track": "track",
    "write_track": "track",
    "map_recognizer": "track",
    "map_targets": "track",
    "record_drive": "recording",
    "LiveView": "live",
    "Pacer": "pacing",
    "paced": "pacing",
}
"""Name -> the module of this package that defines it, imported on first use."""

__all__ = [
    "POOL_START_S",
    "PROBE_IMAGES",
    "RESULT_KEYS",
    "BatchSummary",
    "LiveView",
    "Pacer",
    "RecognizerSpec",
    "WatchSummary",
    "map_recognizer",
    "map_targets",
    "paced",
    "pool_size",
    "recognize_file",
    "record_drive",
    "run_batch",
    "scan_output",
    "track",
    "watch",
    "write_track",
]

__getattr__, __dir__ = lazy_names(__name__, LAZY_NAMES)
