"""The embedded executor: N 'spawn'ed worker processes on this machine.

The API process owns: the wake counter (bumped on submission), one frame queue per worker (drained
by a thread into the viewer, for pace="realtime" runs), the reaper, and a supervisor that restarts
a worker process that died (e.g. SIGKILL) so the pool stays at N.
"""

from __future__ import annotations

import gc
import logging
import multiprocessing as mp
import os
import queue
import threading
import time
from dataclasses import dataclass
from multiprocessing import synchronize
from typing import Any

from app.db import Database
from app.executors.base import FrameSink, Reaper
from app.executors.worker import WorkerSpec, worker_main

log = logging.getLogger("beamsense.executor")
FRAME_QUEUE_SIZE = 2000


@dataclass
class _Slot:
    index: int
    process: Any
    frames: Any
    started: float = 0.0
    quick_deaths: int = 0  # consecutive deaths soon after start: back off before respawning

    @property
    def name(self) -> str:
        return f"local-{self.index}:{self.process.pid}"


class LocalExecutor:
    def __init__(
        self,
        db: Database,
        database_url: str,
        *,
        workers: int,
        lease_s: float,
        heartbeat_s: float,
        poll_s: float,
        frame_sink: FrameSink | None = None,
        nice: int = 10,
    ):
        self.db = db
        self.database_url = database_url
        self.n_workers = workers
        self.lease_s, self.heartbeat_s, self.poll_s = lease_s, heartbeat_s, poll_s
        self.frame_sink = frame_sink
        self.nice = nice
        self.ctx = mp.get_context("spawn")
        self.stop_event: synchronize.Event | None = self.ctx.Event()
        self.wake = self.ctx.RawValue("Q", 0)  # lock-free: a killed worker cannot wedge it
        self._wake_lock = threading.Lock()
        self._slots: list[_Slot] = []
        self._slots_lock = threading.Lock()
        self._stopping = threading.Event()
        self._threads: list[threading.Thread] = []
        self.restarts = 0
        self.reaper = Reaper(
            db, interval_s=max(0.25, min(lease_s / 4, 5.0)), on_requeue=self.notify
        )

    # lifecycle -----------------------------------------------------------------------------
    def start(self) -> None:
        with self._slots_lock:
            self._slots = [self._spawn(i) for i in range(self.n_workers)]
        self.reaper.start()
        for target, name in ((self._supervise, "supervisor"), (self._drain_frames, "frames")):
            t = threading.Thread(target=target, name=f"beamsense-{name}", daemon=True)
            t.start()
            self._threads.append(t)

    def stop(self, timeout_s: float = 15.0) -> None:
        if self._stopping.is_set():
            return
        self._stopping.set()
        if self.stop_event is not None:  # workers release their jobs at the next poll and exit
            self.stop_event.set()
        self.reaper.stop()
        deadline = time.monotonic() + timeout_s
        for slot in self._slots:
            slot.process.join(max(0.1, deadline - time.monotonic()))
        for slot in self._slots:
            if slot.process.is_alive():
                log.warning("worker %s did not stop; terminating", slot.name)
                slot.process.terminate()
                slot.process.join(3)
            if slot.process.is_alive():
                slot.process.kill()
                slot.process.join(3)
        for t in self._threads:
            t.join(timeout=2)
        for slot in self._slots:
            slot.frames.close()
            slot.frames.cancel_join_thread()
        # Drop the queues and events now, so their named semaphores are unlinked here rather
        # than reported as leaked by the resource tracker at exit.
        with self._slots_lock:
            self._slots = []
        self.stop_event = None
        gc.collect()

    def notify(self) -> None:
        with self._wake_lock:
            self.wake.value += 1

    def describe(self) -> dict[str, Any]:
        with self._slots_lock:
            workers = [
                {"name": s.name, "pid": s.process.pid, "alive": s.process.is_alive()}
                for s in self._slots
            ]
        return {"kind": "local", "workers": workers, "restarts": self.restarts}

    # internals -----------------------------------------------------------------------------
    def _spawn(self, index: int) -> _Slot:
        frames = self.ctx.Queue(FRAME_QUEUE_SIZE) if self.frame_sink is not None else None
        spec = WorkerSpec(
            database_url=self.database_url,
            name=f"local-{index}",
            lease_s=self.lease_s,
            heartbeat_s=self.heartbeat_s,
            poll_s=self.poll_s,
            parent_pid=os.getpid(),
            nice=self.nice,
        )
        process = self.ctx.Process(
            target=worker_main,
            args=(spec, self.stop_event, self.wake, frames),
            name=f"beamsense-worker-{index}",
            daemon=True,
        )
        process.start()
        return _Slot(
            index=index, process=process, frames=frames or _NoQueue(), started=time.monotonic()
        )

    def _supervise(self) -> None:
        """Restart dead workers; their jobs come back through the reaper when the lease expires.

        A worker that keeps dying right after start (a broken install) is restarted with an
        exponential back-off (up to a minute) instead of in a tight loop."""
        while not self._stopping.wait(0.5):
            now = time.monotonic()
            with self._slots_lock:
                for i, slot in enumerate(self._slots):
                    if slot.process.is_alive() or self._stopping.is_set():
                        continue
                    quick = now - slot.started < 10
                    deaths = slot.quick_deaths + 1 if quick else 0
                    if quick and now - slot.started < min(60.0, 2.0**deaths):
                        continue  # not yet: wait out the back-off
                    log.warning(
                        "worker %s exited with %s; restarting", slot.name, slot.process.exitcode
                    )
                    slot.frames.close()
                    self._slots[i] = self._spawn(slot.index)
                    self._slots[i].quick_deaths = deaths
                    self.restarts += 1

    def _drain_frames(self) -> None:
        if self.frame_sink is None:
            return
        while not self._stopping.is_set():
            with self._slots_lock:
                queues = [s.frames for s in self._slots]
            got = False
            for q in queues:
                for _ in range(200):
                    try:
                        run_id, frame = q.get_nowait()
                    except (queue.Empty, OSError, ValueError):
                        break
                    got = True
                    try:
                        self.frame_sink(run_id, frame)
                    except Exception:
                        log.exception("publishing a frame failed")
            if not got:
                time.sleep(0.01)


class _NoQueue:
    def get_nowait(self) -> Any:
        raise queue.Empty

    def close(self) -> None:
        pass

    def cancel_join_thread(self) -> None:
        pass
