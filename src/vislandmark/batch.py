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
naming the file and the line, rather than mixing outputs.

A bag (see :mod:`vislandmark.sources.bags`) is read in this process, frame by frame: each line
is the result object with ``frame`` (the index in the topic) and ``stamp`` (the header stamp,
seconds) after ``image`` (the bag), and resuming skips the frames already written.

Workers: a ``concurrent.futures.ProcessPoolExecutor`` whose initializer builds the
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
import multiprocessing
import os
import signal
import time
from collections import deque
from collections.abc import Callable, Sequence
from concurrent.futures import BrokenExecutor, Future, ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ._progress import ProgressBar
from .extraction.logtable import LogTable
from .recognition.recognizer import Recognizer
from .sources import MAX_PIXELS, BagSource, ImageFileError, is_bag, list_images, read_image
from .targets import builtin_targets, resolve_target

RESULT_KEYS = ("image", "width", "height", "detections", "elapsed_ms")
"""The keys of a result line, in order (see ``docs/formats.md``, *The detection JSON line*)."""

POOL_START_S = 1.5
"""Seconds a pool of worker processes takes to start: spawned, the package imported and the
recognizer built (measured 1.45 s on two cores with the kernels cached)."""

PROBE_IMAGES = 8
"""Images recognised in this process, and timed, before a pool is sized."""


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
    if isinstance(recognizer, RecognizerSpec):
        spec, built = recognizer, recognizer.build()
    elif isinstance(recognizer, Recognizer):
        spec, built = None, recognizer
    else:
        raise TypeError(
            "The parameter `recognizer` must be a RecognizerSpec or a Recognizer, got "
            f"{type(recognizer).__name__}"
        )
    output = Path(output_jsonl)
    if topic is not None and not (isinstance(inputs, (str, os.PathLike)) and is_bag(inputs)):
        raise ValueError(f"topic {topic!r}: {inputs} is not a bag")
    if isinstance(inputs, (str, os.PathLike)) and is_bag(inputs):
        return _run_bag(inputs, built, output, resume, progress, stream, topic, max_pixels)
    names = list_images(inputs)
    done, failed, repaired = _scan(output) if resume else (set(), set(), 0)
    todo = [n for n in names if n not in done]
    retry = {n for n in todo if n in failed}
    if retry:
        _drop_error_lines(output, retry)
    skipped = len(names) - len(todo)

    bar, report = _progress(len(names), output, progress, stream)
    tally = _Tally()
    interrupted = False
    start = time.perf_counter()
    mode = "a" if resume and output.exists() else "w"

    def on_line() -> None:
        report(skipped + tally.written)

    used = 1 if dask is None else workers
    try:
        with open(output, mode, encoding="utf-8") as out:
            rest = todo
            if dask is None and workers > 1:
                probe, rest = todo[:PROBE_IMAGES], todo[PROBE_IMAGES:]
                tick = time.perf_counter()
                with _executor(spec, built, 1, None, max_pixels) as submit:
                    _write_in_order(probe, submit, out, 1, tally, on_line)
                per_image = (time.perf_counter() - tick) / max(len(probe), 1)
                used = pool_size(workers, len(rest), per_image)
            if rest:
                window = 4 * max(used, 2) if dask is None else 256
                with _executor(spec, built, used, dask, max_pixels) as submit:
                    _write_in_order(rest, submit, out, window, tally, on_line)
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


def _run_bag(path, recognizer, output, resume, progress, stream, topic, max_pixels):
    """The frames of a bag's image topic into the output, in this process."""
    source = BagSource(path, topic, max_pixels=max_pixels)
    name = os.fspath(path)
    done, failed, repaired = _scan(output) if resume else (set(), set(), 0)
    retry = {k for k in failed if k.startswith(name + "#")}
    if retry:
        _drop_error_lines(output, retry)
    bar, report = _progress(source.total or 0, output, progress, stream)
    tally, skipped, interrupted = _Tally(), 0, False
    start = time.perf_counter()
    mode = "a" if resume and output.exists() else "w"
    try:
        with source, open(output, mode, encoding="utf-8") as out:
            for frame in source:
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
    frames = skipped + tally.written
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


def scan_output(path: str | os.PathLike) -> tuple[set[str], int]:
    """The images an output file has a line for, after cutting off a cut-short last line.

    Parameters
    ----------
    path : str or path
        A JSON-lines file written by :func:`run_batch`; a missing file is an empty one.

    Returns
    -------
    images : set of str
        The ``"image"`` of every line.
    repaired : int
        Bytes removed from the end of the file (0 when its last line was whole).

    Raises
    ------
    ValueError
        A line before the last that is not an object with an ``"image"``, naming the file and
        the line number.
    """
    done, failed, repaired = _scan(path)
    return done | failed, repaired


def _scan(path: str | os.PathLike) -> tuple[set[str], set[str], int]:
    """(images with a result line, images with an error line, bytes cut off the end); a bag's
    frame is keyed ``BAG#INDEX``."""
    path = Path(path)
    if not path.exists():
        return set(), set(), 0
    data = path.read_bytes()
    *whole, tail = data.split(b"\n")  # tail: the text after the last newline, a cut-short line
    done: set[str] = set()
    failed: set[str] = set()
    for number, raw in enumerate(whole, start=1):
        key = _key_of(raw)
        if key is None:
            raise ValueError(
                f"{path}: line {number} is not a vislandmark batch line (a JSON object with "
                '"image"); give another output file, or resume=False to overwrite it'
            )
        (failed if key[1] else done).add(key[0])
    failed -= done
    good_end = len(data) - len(tail)
    repaired = len(data) - good_end
    if repaired:
        with open(path, "r+b") as f:
            f.truncate(good_end)
    return done, failed, repaired


def _drop_error_lines(path: Path, keys: set[str]) -> None:
    """Rewrite ``path`` without the error lines of ``keys`` (atomically, through a new file)."""
    lines = path.read_bytes().split(b"\n")[:-1]
    kept = [raw for raw in lines if not ((k := _key_of(raw)) and k[1] and k[0] in keys)]
    new = path.with_name(path.name + ".resume")
    new.write_bytes(b"".join(raw + b"\n" for raw in kept))
    os.replace(new, path)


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


def _write_in_order(todo, submit, out, window: int, tally: _Tally, on_line) -> None:
    """Keep ``window`` images in flight; write each line when every earlier one is written."""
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
    except KeyboardInterrupt:
        for _, future in pending:
            future.cancel()
        raise


# ---------------------------------------------------------------------------------------------
# Workers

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


class _executor:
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


def _key_of(raw: bytes) -> tuple[str, bool] | None:
    """(the line's key, whether it is an error line), or None for a line that is not ours."""
    try:
        obj = json.loads(raw)
    except ValueError:
        return None
    if not (isinstance(obj, dict) and isinstance(obj.get("image"), str)):
        return None
    key = obj["image"] if "frame" not in obj else f"{obj['image']}#{obj['frame']}"
    return key, "error" in obj


def _absolute_if_file(name: str) -> str:
    if name.endswith((".yaml", ".yml")) or os.path.exists(name):
        return os.path.abspath(name)
    return name
