"""The live view's cost to track: a drive tracked alone, and with the view serving, recording,
and watched by a client, then played at its recorded rate with a client watching.

The drive (``simulate_drive``, 15 frames/s) is written as an MCAP bag and its frames read into
memory once, so that the times are of recognition, tracking and the view, not of decoding.
Each variant runs ``--repeats`` times, interleaved with the others; the table gives the
median seconds, frames a second and the ratio to tracking alone. The client is a Foxglove
WebSocket client (``foxglove.sdk.v1``, the ``websockets`` package) subscribed to every
channel, counting what it receives. The aim: with no client, within 1.2x of tracking alone;
at the recorded rate with a client, the recording's duration held.

    python benchmarks/bench_live.py [--duration 6] [--repeats 5]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import statistics
import tempfile
import threading
import time
from pathlib import Path

from _common import print_table, ratio, single_thread

from vislandmark.apps.live import PROTOCOL, LiveView
from vislandmark.apps.pacing import paced
from vislandmark.apps.recording import record_drive
from vislandmark.apps.track import map_recognizer, track
from vislandmark.sources.bags import BagSource, read_odometry
from vislandmark.synth.drive import simulate_drive


class Client:
    """A Foxglove client in a thread, subscribed to every channel until the server closes."""

    def __init__(self, port: int, topics: int) -> None:
        self.port, self.topics = port, topics
        self.messages = 0
        self.ready = threading.Event()
        self.thread = threading.Thread(target=lambda: asyncio.run(self._run()), daemon=True)
        self.thread.start()

    async def _run(self) -> None:
        import websockets

        url = f"ws://127.0.0.1:{self.port}"
        async with websockets.connect(url, subprotocols=[PROTOCOL]) as ws:
            channels = {}
            while len(channels) < self.topics:
                msg = json.loads(await ws.recv())
                if msg["op"] == "advertise":
                    channels.update({c["id"]: c for c in msg["channels"]})
            subs = [{"id": i, "channelId": c} for i, c in enumerate(channels)]
            await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
            self.ready.set()
            try:
                async for data in ws:
                    self.messages += isinstance(data, bytes)
            except websockets.ConnectionClosed:
                pass


def tracked(frames, drive, odometry, view=None, realtime=False) -> tuple[float, int]:
    """Seconds to track ``frames`` (fed to ``view``), and the records."""
    source = paced(frames) if realtime else frames
    start = time.perf_counter()
    records = list(
        track(
            source,
            drive.mark_map(),
            camera=drive.camera,
            recognizer=map_recognizer(drive.mark_map(), drive.camera),
            odometry=odometry,
            on_record=None if view is None else view.on_record,
        )
    )
    return time.perf_counter() - start, len(records)


def watched_view(drive):
    """A serving view and a client subscribed to all of it."""
    view = LiveView(drive.mark_map(), serve=("127.0.0.1", 0))
    client = Client(view.port, len(view.topics))
    assert client.ready.wait(10), "the client did not subscribe"
    end = time.monotonic() + 5
    while len(view.subscribed) < len(view.topics) and time.monotonic() < end:
        time.sleep(0.01)
    return view, client


def per_frame(frames, drive, odometry, repeats, tmp) -> list[list[object]]:
    """Microseconds :meth:`LiveView.on_record` takes a frame: serving with no client,
    recording, and serving a client that subscribes to everything."""
    records = []
    collect = type("Collect", (), {"on_record": lambda self, r, f: records.append((r, f))})()
    tracked(frames, drive, odometry, collect)
    rows = []
    for name in ("serving, no client", "recording", "serving, a client"):
        runs = []
        for k in range(repeats):
            client = None
            if name == "recording":
                view = LiveView(drive.mark_map(), serve=None, record=f"{tmp}/frame{k}.mcap")
            elif name == "serving, a client":
                view, client = watched_view(drive)
            else:
                view = LiveView(drive.mark_map(), serve=("127.0.0.1", 0))
            start = time.perf_counter()
            for record, frame in records:
                view.on_record(record, frame)
            runs.append((time.perf_counter() - start) / len(records) * 1e6)
            view.close()
            if client is not None:
                client.thread.join(5)
        rows.append([name, f"{statistics.median(runs):.0f}"])
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=6.0, help="drive seconds")
    parser.add_argument("--repeats", type=int, default=5, help="runs of each variant")
    args = parser.parse_args()
    single_thread()
    drive = simulate_drive(args.duration, 15.0, seed=3)
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / "drive.mcap"
        record_drive(drive, bag, "mcap")
        frames = list(BagSource(bag))
        odometry = read_odometry(bag)
        times: dict[str, list[float]] = {}
        received = []

        def timed(name, make_view=None, close=None):
            view = make_view() if make_view else None
            try:
                t, n = tracked(frames, drive, odometry, view)
            finally:
                if view is not None:
                    view.close()
            if close is not None:
                close()
            times.setdefault(name, []).append(t)
            return n

        for k in range(args.repeats):
            n = timed("track alone")
            timed("--live, no client", lambda: LiveView(drive.mark_map(), serve=("127.0.0.1", 0)))
            out = os.path.join(tmp, f"view{k}.mcap")
            timed(
                "--live-record", lambda out=out: LiveView(drive.mark_map(), serve=None, record=out)
            )
            view, client = watched_view(drive)
            t, _ = tracked(frames, drive, odometry, view)
            view.close()
            client.thread.join(5)
            received.append(client.messages)
            times.setdefault("--live, a client", []).append(t)
        base = statistics.median(times["track alone"])
        rows = [
            [
                name,
                statistics.median(ts),
                f"{n / statistics.median(ts):.0f}",
                ratio(statistics.median(ts), base),
            ]
            for name, ts in times.items()
        ]
        print_table(
            f"track of {n} frames ({args.duration:g} s at 15 frames/s), median of {args.repeats}",
            ["variant", "s", "frames/s", "vs alone"],
            rows,
        )
        print(f"  the client received {statistics.median(received):.0f} messages a run (median)")
        print_table(
            "the view alone, per frame (on_record over the records, median of the repeats)",
            ["view", "us a frame"],
            per_frame(frames, drive, odometry, args.repeats, tmp),
        )
        view, client = watched_view(drive)
        t, _ = tracked(frames, drive, odometry, view, realtime=True)
        view.close()
        client.thread.join(5)
        span = frames[-1].timestamp - frames[0].timestamp
        print_table(
            "--realtime with a client watching",
            ["recording s", "played s", "played / recorded", "messages"],
            [[span, t, ratio(t, span), client.messages]],
        )


if __name__ == "__main__":
    main()
