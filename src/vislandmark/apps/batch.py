"""Recognise every image of a folder on all cores, or on a Dask cluster, into a JSON-lines file.

:func:`run_batch` writes one line per image, in input order, each flushed as it is written:

* an image that was recognised: the object of ``vislandmark recognize --json``,
  ``{"image", "width", "height", "detections", "elapsed_ms"}`` and nothing else (see
  ``docs/formats.md``, *The detection JSON line*);
* an image that could not be read or recognised: ``{"image": PATH, "error": MESSAGE}``.
  The batch goes on; the summary lists these.

The output is resumable. When it exists (and ``resume`` is on), the images it already has a
result line for are skipped and the new lines are appended, so an interrupted run and its rerun
leave the same lines as one full run (``elapsed_ms`` aside, which is measured anew). Images
whose line is an error are tried again: their error lines are removed first, and the summary
counts them as ``retried``. A last line cut short by an interruption (no newline, or not JSON)
is cut off the file before writing; any other line that is not such an object stops the batch,
naming the file and the line, rather than mixing outputs (:mod:`.resume`).

A bag (see :mod:`vislandmark.sources.bags`) is read in this process, frame by frame: each line
is the result object with ``frame`` (the index in the topic) and ``stamp`` (the header stamp,
seconds) after ``image`` (the bag), and resuming skips the frames already written.

Workers (:mod:`.workers`): a ``concurrent.futures.ProcessPoolExecutor`` whose initializer builds the
:class:`~vislandmark.recognition.Recognizer` once per process; ``workers=1`` runs in the calling
process. A pool costs about :data:`POOL_START_S` to start (processes spawned, the package
imported, the kernels loaded), against some milliseconds an image, so the first
:data:`PROBE_IMAGES` images are recognised in this process and timed, and the pool is sized to
what remains: ``min(workers, remaining time / (2 POOL_START_S))`` processes, none (this
process) below two. With ``dask`` (a scheduler address or a ``distributed.Client``), the same
tasks run on a Dask cluster; the recognizer is sent once to each worker, and the workers must
see the image paths (a shared file system). Dask is an optional dependency: ``pip install
'vislandmark[dask]'``.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections import deque
from collections.abc import Callable, Sequence
from concurrent.futures import BrokenExecutor, Future
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .._progress import ProgressBar
from .._validate import check_type
from ..recognition.recognizer import Recognizer
from ..sources import MAX_PIXELS, BagSource, is_bag, list_images
from .interrupt import FrameInterrupt
from .resume import drop_error_lines, scan_lines
from .workers import Executor, RecognizerSpec

RESULT_KEYS = ("image", "width", "height", "detections", "elapsed_ms")
"""The keys of a result line, in order (see ``docs/formats.md``, *The detection JSON line*)."""

POOL_START_S = 1.5
"""Seconds a pool of worker processes takes to start: spawned, the package imported and the
recognizer built (measured 1.45 s on two cores with the kernels cached)."""

PROBE_IMAGES = 8
"""Images recognised in this process, and timed, before a pool is sized."""


@dataclass(frozen=True)
class BatchSummary:
    """What :func:`run_batch` did.

    Attributes
    ----------
    output : str
        The JSON-lines file.
    images : int
        Images in the input.
    skipped : int
        Images that already had a line in the output (resumed).
    processed : int
        Images given a line by this run, errors included.
    errors : tuple of (str, str)
        (image, message) of the images this run could not read or recognise.
    detections : dict
        Detections per target name, over this run's images.
    elapsed_s : float
        Seconds.
    repaired : int
        Bytes of a cut-short last line removed from the output before resuming.
    interrupted : bool
        Ended by Ctrl-C; rerun to finish.
    retried : int
        Images whose earlier line was an error, tried again by this run (in ``processed``).
    workers : int
        Processes that recognised images: 1 when this process did it alone.
    """

    output: str
    images: int
    skipped: int
    processed: int
    errors: tuple[tuple[str, str], ...] = ()
    detections: dict[str, int] = field(default_factory=dict)
    elapsed_s: float = 0.0
    repaired: int = 0
    interrupted: bool = False
    retried: int = 0
    workers: int = 1

    @property
    def images_per_s(self) -> float:
        """This run's images per second."""
        return self.processed / self.elapsed_s if self.elapsed_s > 0 else 0.0

    @property
    def complete(self) -> bool:
        """Every input image has a line in the output."""
        return self.skipped + self.processed == self.images

    def format(self) -> str:
        """A few readable lines."""
        found = ", ".join(f"{k} {v}" for k, v in sorted(self.detections.items())) or "none"
        lines = [
            f"{self.output}: {self.processed} images in {self.elapsed_s:.2f} s "
            f"({self.images_per_s:.1f}/s, {self.workers} process{'es' * (self.workers > 1)}), "
            f"{self.skipped} already done, {self.retried} retried after an error, "
            f"{len(self.errors)} errors; detections: {found}"
        ]
        if self.repaired:
            lines.append(f"  removed a cut-short last line ({self.repaired} bytes)")
        lines += [f"  error: {message}" for _, message in self.errors]
        if self.interrupted:
            left = self.images - self.skipped - self.processed
            lines.append(f"  interrupted with {left} images to go; run again to resume")
        return "\n".join(lines)


def run_batch(
    inputs: str | os.PathLike | Sequence[str | os.PathLike],
    recognizer: RecognizerSpec | Recognizer,
    output_jsonl: str | os.PathLike,
    *,
    workers: int | None = None,
    resume: bool = True,
    progress: bool | Callable[[int, int], None] | None = None,
    dask: Any = None,
    stream=None,
    topic: str | None = None,
    max_pixels: int = MAX_PIXELS,
) -> BatchSummary:
    """Recognise every image and write one JSON line per image, in input order.

    Parameters
    ----------
    inputs : str, path or sequence of paths
        A folder (its images, natural order), a glob pattern, a list of image files, or a bag.
    recognizer : RecognizerSpec or Recognizer
        What to look for; a spec is built once in each worker.
    output_jsonl : str or path
        The JSON-lines file (see the module notes for its lines).
    workers : int, optional
        Processes, >= 1 (default ``os.cpu_count()``); 1 runs in this process. Ignored with
        ``dask``.
    resume : bool
        Keep the lines already in the output and skip their images (else start afresh).
    progress : bool or callable, optional
        True: a text bar on ``stream``; False: none; None: a bar when ``stream`` is a
        terminal; a callable is called as ``progress(done, total)`` after each line (done
        includes the skipped images).
    dask : str or distributed.Client, optional
        Run on this Dask cluster (a scheduler address such as ``"tcp://host:8786"``).
    stream : file, optional
        Where the bar goes (``sys.stderr``).
    topic : str, optional
        A bag's image topic (default: its only image topic).
    max_pixels : int
        Images (files, bag messages) declaring more pixels are refused before decoding.

    Returns
    -------
    BatchSummary
        Ctrl-C ends the run with the lines written so far intact and ``interrupted`` set.

    Raises
    ------
    SourceError
        A missing folder, or no images.
    ValueError
        A malformed target or table file, a bad ``workers``, an output that holds lines this
        function did not write.
    ImportError
        ``dask`` given without ``dask[distributed]`` installed.
    """
    if workers is None:
        workers = os.cpu_count() or 1
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"The parameter `workers` must be an integer >= 1, got {workers!r}")
    check_type(recognizer, "recognizer", (RecognizerSpec, Recognizer))
    if isinstance(recognizer, RecognizerSpec):
        spec, built = recognizer, recognizer.build()
    else:
        spec, built = None, recognizer
    output = Path(output_jsonl)
    if topic is not None and not (isinstance(inputs, (str, os.PathLike)) and is_bag(inputs)):
        raise ValueError(f"topic {topic!r}: {inputs} is not a bag")
    with FrameInterrupt() as stop:
        if isinstance(inputs, (str, os.PathLike)) and is_bag(inputs):
            return _run_bag(
                inputs, built, output, resume, progress, stream, topic, max_pixels, stop
            )
        work = _Work(spec, built, workers, dask, max_pixels, stop)
        return _run_files(list_images(inputs), work, output, resume, progress, stream)


@dataclass(frozen=True)
class _Work:
    """Who recognises the images: the recognizer (its spec, to build in each worker), the
    most processes, the Dask cluster, the pixel limit, and the Ctrl-C of the run."""

    spec: RecognizerSpec | None
    built: Recognizer
    workers: int
    dask: Any
    max_pixels: int
    stop: FrameInterrupt


def _run_files(names: list[str], work: _Work, output: Path, resume, progress, stream):
    """The images ``names`` into the output, in order; those it already has skipped."""
    done, failed, repaired = scan_lines(output) if resume else (set(), set(), 0)
    todo = [n for n in names if n not in done]
    retry = {n for n in todo if n in failed}
    if retry:
        drop_error_lines(output, retry)
    skipped = len(names) - len(todo)
    bar, report = _progress(len(names), output, progress, stream)
    tally = _Tally()
    interrupted = False
    start = time.perf_counter()
    mode = "a" if resume and output.exists() else "w"
    used = 1 if work.dask is None else work.workers
    try:
        with open(output, mode, encoding="utf-8") as out:
            used = _recognize_files(todo, work, out, tally, lambda: report(skipped + tally.written))
    except KeyboardInterrupt:
        interrupted = True
    except BrokenExecutor as exc:
        raise OSError(
            f"{output}: a worker process ended abruptly ({exc}); the lines written so far are "
            "kept, run again to resume (with fewer --workers if memory ran out)"
        ) from None
    finally:
        bar.close()
    return tally.summary(
        output, len(names), skipped, start, repaired, interrupted, len(retry), workers=used
    )


def _recognize_files(todo: list[str], work: _Work, out, tally: _Tally, on_line) -> int:
    """Write the line of each image of ``todo``; return the processes that recognised them.

    Without Dask and with more than one worker allowed, the first :data:`PROBE_IMAGES` are
    recognised in this process and timed, and the pool is sized to what remains
    (:func:`pool_size`)."""
    used = 1 if work.dask is None else work.workers
    rest = todo
    if work.dask is None and work.workers > 1:
        probe, rest = todo[:PROBE_IMAGES], todo[PROBE_IMAGES:]
        tick = time.perf_counter()
        with Executor(work.spec, work.built, 1, None, work.max_pixels) as submit:
            _write_in_order(probe, submit, out, 1, tally, on_line, work.stop)
        per_image = (time.perf_counter() - tick) / max(len(probe), 1)
        used = pool_size(work.workers, len(rest), per_image)
    if rest:
        window = 4 * max(used, 2) if work.dask is None else 256
        with Executor(work.spec, work.built, used, work.dask, work.max_pixels) as submit:
            _write_in_order(rest, submit, out, window, tally, on_line, work.stop)
    return used


def pool_size(workers: int, images: int, per_image_s: float) -> int:
    """Processes worth starting for ``images`` of ``per_image_s`` seconds each, at most
    ``workers``: 1 (this process) unless the work outweighs twice a pool's start per process.

    Parameters
    ----------
    workers : int
        The most processes wanted.
    images : int
        Images to go.
    per_image_s : float
        Seconds an image takes in one process.
    """
    worth = math.floor(images * per_image_s / (2 * POOL_START_S))
    return max(1, min(workers, worth)) if worth >= 2 else 1


def _run_bag(path, recognizer, output, resume, progress, stream, topic, max_pixels, stop):
    """The frames of a bag's image topic into the output, in this process."""
    source = BagSource(path, topic, max_pixels=max_pixels)
    name = os.fspath(path)
    done, failed, repaired = scan_lines(output) if resume else (set(), set(), 0)
    retry = {k for k in failed if k.startswith(name + "#")}
    if retry:
        drop_error_lines(output, retry)
    bar, report = _progress(source.total or 0, output, progress, stream)
    tally, skipped, interrupted = _Tally(), 0, False
    start = time.perf_counter()
    mode = "a" if resume and output.exists() else "w"
    try:
        with source, open(output, mode, encoding="utf-8") as out:
            for frame in source:
                stop.check()
                if f"{name}#{frame.index}" in done:
                    skipped += 1
                    continue
                tick = time.perf_counter()
                result = recognizer.recognize(frame.image)
                elapsed = (time.perf_counter() - tick) * 1000.0
                line = result.to_json(name, elapsed, frame=frame.index, stamp=frame.timestamp)
                out.write(json.dumps(line) + "\n")
                out.flush()
                tally.add(f"{name}#{frame.index}", [d.target for d in result.detections], None)
                report(skipped + tally.written)
            for d in source.dropped:
                message = f"{name}: frame {d.index}: {d.reason}"
                if f"{name}#{d.index}" not in done:
                    line = {"image": name, "frame": d.index, "error": message}
                    out.write(json.dumps(line) + "\n")
                    tally.written += 1
                tally.errors.append((f"{name}#{d.index}", message))
    except KeyboardInterrupt:
        interrupted = True
    finally:
        bar.close()
    frames = max(source.total or 0, skipped + tally.written)  # the topic's, not those read
    return tally.summary(output, frames, skipped, start, repaired, interrupted, len(retry))


def _progress(total: int, output: Path, progress, stream) -> tuple[ProgressBar, Callable]:
    """The bar of a run (see :func:`run_batch`'s ``progress``) and the function that reports
    how many inputs are done to it and to a ``progress`` callable."""
    callback = progress if callable(progress) else None
    bar = ProgressBar(
        total,
        label=output.name,
        enabled=None if progress is None else (bool(progress) and callback is None),
        stream=stream,
    )

    def report(done: int) -> None:
        bar.update(done)
        if callback is not None:
            callback(done, total)

    return bar, report


@dataclass
class _Tally:
    written: int = 0
    errors: list[tuple[str, str]] = field(default_factory=list)
    detections: dict[str, int] = field(default_factory=dict)

    def add(self, key: str, targets, error: str | None) -> None:
        """Count one written line: its detections' targets, or its error."""
        self.written += 1
        if error is None:
            for t in targets:
                self.detections[t] = self.detections.get(t, 0) + 1
        else:
            self.errors.append((key, error))

    def summary(
        self, output, images, skipped, start, repaired, interrupted, retried, **extra
    ) -> BatchSummary:
        """The run's summary; ``start`` is its ``time.perf_counter()`` at the start."""
        return BatchSummary(
            output=str(output),
            images=images,
            skipped=skipped,
            processed=self.written,
            errors=tuple(self.errors),
            detections=self.detections,
            elapsed_s=time.perf_counter() - start,
            repaired=repaired,
            interrupted=interrupted,
            retried=retried,
            **extra,
        )


def _write_in_order(todo, submit, out, window: int, tally: _Tally, on_line, stop) -> None:
    """Keep ``window`` images in flight; write each line when every earlier one is written;
    stop between lines at Ctrl-C (``stop``, a :class:`FrameInterrupt`)."""
    pending: deque[tuple[str, Future]] = deque()
    queue = iter(todo)
    try:
        for name in queue:
            pending.append((name, submit(name)))
            if len(pending) >= window:
                break
        while pending:
            name, future = pending.popleft()
            line, targets, error = future.result()
            out.write(line + "\n")
            out.flush()
            tally.add(name, targets, error)
            name = next(queue, None)
            if name is not None:
                pending.append((name, submit(name)))
            on_line()
            stop.check()
    except KeyboardInterrupt:
        for _, future in pending:
            future.cancel()
        raise
