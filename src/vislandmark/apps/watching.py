"""Watching a source: recognising its frames as they come, reading ahead in a thread."""

from __future__ import annotations

import os
import queue
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

from .._progress import ProgressBar
from .._validate import check_type
from ..recognition.recognizer import Recognition, Recognizer
from ..sources.frames import CapturedFrame, Dropped, Source, SourceError, SourceStats
from ..sources.opening import open_source
from .pacing import Pacer


@dataclass(frozen=True)
class WatchSummary:
    """What :func:`watch` did.

    Attributes
    ----------
    source : str
        The source's name.
    frames : int
        Frames yielded by the source.
    processed : int
        Frames recognised (every ``every``-th).
    detections : dict
        Detections per target name, over the processed frames.
    elapsed_s : float
        Seconds from the first read to the end.
    fps : float
        ``frames / elapsed_s``, frames per second.
    dropped : tuple of Dropped
        Frames the source could not give, with the reason.
    stats : SourceStats
        The source's counters at the end.
    interrupted : bool
        Ended by Ctrl-C (KeyboardInterrupt).
    error : str or None
        Why the source stopped early (a camera lost for good), else None.
    """

    source: str
    frames: int
    processed: int
    detections: dict[str, int]
    elapsed_s: float
    fps: float
    dropped: tuple[Dropped, ...] = ()
    stats: SourceStats = field(default_factory=SourceStats)
    interrupted: bool = False
    error: str | None = None

    @property
    def corrupt(self) -> int:
        """Frames dropped."""
        return sum(d.count for d in self.dropped)

    def to_json(self) -> dict:
        """The summary as a JSON object."""
        return {
            "source": self.source,
            "frames": self.frames,
            "processed": self.processed,
            "detections": dict(self.detections),
            "elapsed_s": round(self.elapsed_s, 3),
            "fps": round(self.fps, 2),
            "dropped": [
                {"index": d.index, "count": d.count, "reason": d.reason} for d in self.dropped
            ],
            "retries": self.stats.retries,
            "reconnects": self.stats.reconnects,
            "interrupted": self.interrupted,
            "error": self.error,
        }

    def format(self) -> str:
        """A few readable lines."""
        found = ", ".join(f"{k} {v}" for k, v in sorted(self.detections.items())) or "none"
        lines = [
            f"{self.source}: {self.frames} frames, {self.processed} recognised in "
            f"{self.elapsed_s:.2f} s ({self.fps:.1f} frames/s); detections: {found}"
        ]
        if self.stats.retries or self.stats.reconnects:
            lines.append(
                f"  {self.stats.retries} reads retried, {self.stats.reconnects} reconnects"
            )
        for d in self.dropped:
            lines.append(
                f"  dropped frame {d.index}"
                + (f" (+{d.count - 1})" if d.count > 1 else "")
                + f": {d.reason}"
            )
        if self.interrupted:
            lines.append("  interrupted")
        if self.error:
            lines.append(f"  stopped: {self.error}")
        return "\n".join(lines)


def watch(
    source: Source | int | str | os.PathLike,
    recognizer: Recognizer,
    *,
    every: int = 1,
    max_frames: int | None = None,
    on_result: Callable[[CapturedFrame, Recognition, float], None] | None = None,
    on_frame: Callable[[CapturedFrame, Recognition | None], None] | None = None,
    realtime: bool = False,
    progress: bool | None = None,
    stream=None,
    prefetch: int = 2,
) -> WatchSummary:
    """Recognise the frames of a source as they come; Ctrl-C ends with the summary.

    Parameters
    ----------
    source : Source, or a spec for :func:`open_source`
        A spec is opened (with the recognizer table's depth) and closed here; a ``Source`` is
        consumed and closed.
    recognizer : Recognizer
        What to look for.
    every : int
        Recognise frames whose index is a multiple of ``every`` (1: all), >= 1.
    max_frames : int, optional
        Stop after this many frames from the source.
    on_result : callable, optional
        ``on_result(frame, recognition, elapsed_ms)`` after each recognised frame.
    on_frame : callable, optional
        ``on_frame(frame, recognition)`` after every frame, ``recognition`` None for the frames
        not recognised (``every``): a view of the source
        (:class:`~vislandmark.apps.live.LiveView`).
    realtime : bool
        Hold each frame until its stamp is due (:class:`~vislandmark.apps.pacing.Pacer`): a
        recording played at its recorded rate. A camera's frames come at their own rate.
    progress : bool, optional
        A text bar on ``stream`` for sources of known length; None: only when ``stream`` is a
        terminal.
    stream : file, optional
        Where the bar goes (``sys.stderr``).
    prefetch : int
        Frames read ahead by a background thread, so that decoding (or the camera's wait)
        overlaps recognition; 0 reads in the calling thread. At the end or on Ctrl-C the read
        ahead frames (at most ``prefetch``) are discarded.

    Returns
    -------
    WatchSummary
    """
    _check_counts(every, max_frames, prefetch)
    check_type(recognizer, "recognizer", Recognizer)
    if not isinstance(source, Source):
        source = open_source(source, bits=recognizer.table.bits)
    total = source.total if max_frames is None else min(source.total or max_frames, max_frames)
    bar = ProgressBar(
        total, label=Path(source.name).name or source.name, enabled=progress, stream=stream
    )
    tally = _Tally()
    loop = _Loop(recognizer, every, max_frames, on_result, on_frame, realtime, bar)
    start = time.perf_counter()
    try:
        _consume(source, loop, tally, prefetch)
    finally:
        bar.close()
    elapsed = time.perf_counter() - start
    return WatchSummary(
        source=source.name,
        frames=tally.frames,
        processed=tally.processed,
        detections=tally.detections,
        elapsed_s=elapsed,
        fps=tally.frames / elapsed if elapsed > 0 else 0.0,
        dropped=tuple(source.dropped),
        stats=source.stats,
        interrupted=tally.interrupted,
        error=tally.error,
    )


def _consume(source: Source, loop: _Loop, tally: _Tally, prefetch: int) -> None:
    """Run ``loop`` over ``source`` (read ahead by ``prefetch`` frames) and release it; Ctrl-C
    and a source lost for good end it, said in ``tally``."""
    try:
        with source:
            frames = source if not prefetch else _read_ahead(source, prefetch, loop.max_frames)
            try:
                loop.run(frames, tally)
            finally:
                # the reading thread stops before the source is released, whatever ends the
                # loop (the end, Ctrl-C, or a reader of our output that went away): a video
                # released while another thread decodes from it aborts the process
                if prefetch:
                    frames.close()
    except KeyboardInterrupt:
        tally.interrupted = True
    except SourceError as exc:
        tally.error = str(exc)


def _check_counts(every, max_frames, prefetch) -> None:
    """Refuse an ``every``, ``max_frames`` or ``prefetch`` out of range, naming it."""
    if isinstance(every, bool) or not isinstance(every, int) or every < 1:
        raise ValueError(f"The parameter `every` must be an integer >= 1, got {every!r}")
    if max_frames is not None and (
        isinstance(max_frames, bool) or not isinstance(max_frames, int) or max_frames < 0
    ):
        raise ValueError(f"The parameter `max_frames` must be an integer >= 0, got {max_frames!r}")
    if isinstance(prefetch, bool) or not isinstance(prefetch, int) or prefetch < 0:
        raise ValueError(f"The parameter `prefetch` must be an integer >= 0, got {prefetch!r}")


@dataclass
class _Tally:
    """What the loop has counted so far."""

    frames: int = 0
    processed: int = 0
    detections: dict[str, int] = field(default_factory=dict)
    interrupted: bool = False
    error: str | None = None


@dataclass
class _Loop:
    """One pass over the frames: paced, recognised every ``every``-th, handed to the hooks."""

    recognizer: Recognizer
    every: int
    max_frames: int | None
    on_result: Callable | None
    on_frame: Callable | None
    realtime: bool
    bar: ProgressBar

    def run(self, frames, tally: _Tally) -> None:
        """Consume ``frames`` into ``tally``, to their end or ``max_frames``."""
        pacer = Pacer() if self.realtime else None
        for frame in frames:
            if self.max_frames is not None and tally.frames >= self.max_frames:
                break
            if pacer is not None:
                pacer.wait(frame.timestamp)
            tally.frames += 1
            result = self.recognise(frame, tally) if frame.index % self.every == 0 else None
            if self.on_frame is not None:
                self.on_frame(frame, result)
            self.bar.update(frame.index + 1 if self.max_frames is None else tally.frames)

    def recognise(self, frame: CapturedFrame, tally: _Tally) -> Recognition:
        """The frame's recognition, counted and handed to ``on_result``."""
        tick = time.perf_counter()
        result = self.recognizer.recognize(frame.image)
        elapsed_ms = (time.perf_counter() - tick) * 1000.0
        tally.processed += 1
        for d in result.detections:
            tally.detections[d.target] = tally.detections.get(d.target, 0) + 1
        if self.on_result is not None:
            self.on_result(frame, result, elapsed_ms)
        return result


def _read_ahead(source: Source, depth: int, limit: int | None) -> Iterator[CapturedFrame]:
    """The frames of ``source`` read by a background thread, ``depth`` ahead of the consumer."""
    frames: queue.Queue = queue.Queue(maxsize=depth)
    stop = threading.Event()
    end = object()

    def put(item) -> bool:
        while not stop.is_set():
            try:
                frames.put(item, timeout=0.05)
                return True
            except queue.Full:
                continue
        return False

    def reader() -> None:
        try:
            for count, frame in enumerate(source, start=1):
                if not put(frame) or (limit is not None and count >= limit):
                    break
            put((end, None))
        except BaseException as exc:  # handed to the consumer, which raises it
            put((end, exc))

    thread = threading.Thread(target=reader, name=f"read {source.name}", daemon=True)
    thread.start()
    try:
        while True:
            item = frames.get()
            if isinstance(item, tuple) and item[0] is end:
                if item[1] is not None:
                    raise item[1]
                return
            yield item
    finally:
        stop.set()
        thread.join()
