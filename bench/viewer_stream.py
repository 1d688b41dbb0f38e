"""Viewer replay stream: scene updates per second and bytes per second, per client, for 1 and 5
simultaneous clients (goal: >= 30 updates/s each with 5 clients on 2 cores).

A real run (``sim.run.simulate``, strategy push, k = 0.2) is replayed by the real viewer
(``app.viewer``) on 127.0.0.1. Each client is a minimal websocket client speaking viser's wire
protocol (msgpack, zstd-compressed, over a websocket): it answers the page-query probe with
``?run=ID`` as a browser tab would, then counts what arrives. An *update* is one pose of the body
(``SetPositionMessage`` for ``/robot/body``); bytes are everything on the wire. A client first
sends a camera message, as a browser does (viser counts a client as connected from then). Bounded: each
measurement lasts ``WINDOW_S`` and the script stops by itself.

The landscape slice is on, as a tab has it by default: its map follows the body's X, and the
script prints how often its image (``/slice/heatmap``) was resent per client.

    .venv/bin/python bench/viewer_stream.py
"""

from __future__ import annotations

import asyncio
import collections
import os
import statistics
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import msgspec
import viser
import websockets
import zstandard

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from app.viewer.server import Viewer  # noqa: E402
from sim.config import RunConfig  # noqa: E402
from sim.run import simulate  # noqa: E402

RUN_ID = "bench-run"
WINDOW_S = 5.0  # measured after every client shows the body moving
CONNECT_TIMEOUT_S = 30.0


class OneRun:
    """A RunSource holding one stored result."""

    def __init__(self, result: dict[str, Any]) -> None:
        self.result = result

    def list_runs(self, limit: int) -> list[dict[str, Any]]:
        return [{"id": RUN_ID, "strategy": "push", "status": "succeeded", "created_at": ""}]

    def load_result(self, run_id: str) -> dict[str, Any] | None:
        return self.result if run_id == RUN_ID else None


CAMERA = {
    "type": "ViewerCameraMessage",
    "wxyz": (1.0, 0.0, 0.0, 0.0),
    "position": (0.1, -0.66, 0.34),
    "fov": 1.0,
    "near": 0.01,
    "far": 100.0,
    "image_height": 900,
    "image_width": 1400,
    "look_at": (0.06, 0.16, 0.17),
    "up_direction": (0.0, 0.0, 1.0),
}


@dataclass
class Counter:
    frames: int = 0
    bytes: int = 0
    updates: int = 0
    slice_images: int = 0  # messages carrying /slice/heatmap (its image on every new X)
    first_update: float | None = None
    kinds: collections.Counter[str] = field(default_factory=collections.Counter)


def decode(frame: bytes) -> list[dict[str, Any]]:
    """viser's hybrid frame: 8-byte raw size, 8-byte compressed size, zstd msgpack, buffers."""
    raw_size = int.from_bytes(frame[0:8], "little")
    compressed = int.from_bytes(frame[8:16], "little")
    inner = zstandard.ZstdDecompressor().decompress(frame[16 : 16 + compressed], raw_size)
    return msgspec.msgpack.decode(inner)["messages"]


async def client(url: str, counter: Counter, stop: asyncio.Event) -> None:
    protocol = f"viser-v{viser.__version__}"
    async with websockets.connect(url, subprotocols=[protocol], max_size=None) as ws:
        # A browser tab reports its camera first; viser counts a client as connected from then.
        await ws.send(msgspec.msgpack.encode(CAMERA))
        while not stop.is_set():
            try:
                frame = await asyncio.wait_for(ws.recv(), timeout=0.5)
            except TimeoutError:
                continue
            assert isinstance(frame, bytes)
            counter.frames += 1
            counter.bytes += len(frame)
            for message in decode(frame):
                kind = message.get("type")
                counter.kinds[str(kind)] += 1
                if kind == "LocalStorageGetItemRequestMessage":  # the page-query probe
                    reply = {
                        "type": "LocalStorageGetItemResponseMessage",
                        "value": f"?run={RUN_ID}",
                        "error": None,
                        "request_uuid": message["request_uuid"],
                    }
                    await ws.send(msgspec.msgpack.encode(reply))
                elif message.get("name") == "/slice/heatmap" and kind != "ImageMessage":
                    counter.slice_images += 1
                elif kind == "SetPositionMessage" and message.get("name") == "/robot/body":
                    counter.updates += 1
                    if counter.first_update is None:
                        counter.first_update = time.monotonic()


async def measure(
    url: str, n_clients: int
) -> tuple[list[tuple[float, float, float]], dict[str, float]]:
    """(updates/s, bytes/s, slice images/s) per client over WINDOW_S once all clients are
    playing, and the first client's messages/s by type."""
    stop = asyncio.Event()
    counters = [Counter() for _ in range(n_clients)]
    tasks = [asyncio.create_task(client(url, c, stop)) for c in counters]
    try:
        deadline = time.monotonic() + CONNECT_TIMEOUT_S
        while any(c.first_update is None for c in counters):
            if time.monotonic() > deadline:
                raise RuntimeError("clients did not start receiving the replay")
            await asyncio.sleep(0.05)
        await asyncio.sleep(0.5)  # past the first scene sync
        start = [(c.updates, c.bytes, c.slice_images) for c in counters]
        kinds0 = collections.Counter(counters[0].kinds)
        t0 = time.monotonic()
        await asyncio.sleep(WINDOW_S)
        dt = time.monotonic() - t0
        rates = [
            ((c.updates - u0) / dt, (c.bytes - b0) / dt, (c.slice_images - s0) / dt)
            for c, (u0, b0, s0) in zip(counters, start, strict=True)
        ]
        kinds = {k: (n - kinds0[k]) / dt for k, n in counters[0].kinds.items() if n > kinds0[k]}
        return rates, kinds
    finally:
        stop.set()
        await asyncio.gather(*tasks, return_exceptions=True)


def main() -> None:
    config = RunConfig.from_dict({"strategy": "push", "beams": {"k1": 0.2, "k2": 0.2}})
    result = simulate(config).to_json()
    duration = result["series"]["t_s"][-1]
    print(f"replayed run: push, k = 0.2 N m/rad, {duration:.1f} s simulated at 1x")
    print(f"cores: {len(os.sched_getaffinity(0))}, viser {viser.__version__}, window {WINDOW_S} s")
    print(f"{'clients':>7} {'updates/s (min / mean)':>24} {'kB/s per client (mean)':>24}")
    for n in (1, 5):
        viewer = Viewer(host="127.0.0.1", port=0, source=OneRun(result))
        viewer.start()
        try:
            url = viewer.url.replace("http://", "ws://")
            per_client, kinds = asyncio.run(measure(url, n))
        finally:
            viewer.stop()
        rates = [u for u, _, _ in per_client]
        kbps = statistics.mean(b for _, b, _ in per_client) / 1e3
        slices = statistics.mean(s for _, _, s in per_client)
        goal = "meets" if min(rates) >= 30 else "MISSES"
        print(
            f"{n:>7} {min(rates):>11.1f} / {statistics.mean(rates):<10.1f} "
            f"{kbps:>24.1f}   ({goal} >= 30 updates/s per client; slice on, "
            f"{slices:.1f} slice images/s per client)"
        )
        if n == 1:
            top = sorted(kinds.items(), key=lambda kv: -kv[1])[:8]
            print("        messages/s by type: " + ", ".join(f"{k} {v:.0f}" for k, v in top))


if __name__ == "__main__":
    main()
