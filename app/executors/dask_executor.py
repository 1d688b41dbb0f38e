"""BEAMSENSE_EXECUTOR=dask: a dispatcher thread in the API process feeds a Dask cluster.

The database queue stays the source of truth. The dispatcher claims at most as many jobs as the
cluster has threads (so queue order and cancellation stay in the database), submits each to the
scheduler, heartbeats the leases of the jobs in flight on their behalf (with the progress the tasks publish
in a ``distributed.Variable``), relays cancellation via ``distributed.Event``, and completes each job with the same fencing as a local worker. If the API
process dies, the leases expire and the jobs run again after a restart. Realtime runs' live
frames come back through a ``distributed.Queue`` per run, which the dispatcher drains into the
frame sink (the viewer) every loop, about every 50 ms.
"""

from __future__ import annotations

import contextlib
import logging
import os
import socket
import threading
import time
from dataclasses import dataclass
from typing import Any

from app.db import Database
from app.executors.base import FrameSink, Reaper
from app.executors.dask_task import (
    cancel_event_name,
    frames_queue_name,
    progress_variable_name,
    run_on_dask,
)
from app.executors.execution import cancelled_completion, completion_for_error
from app.jobqueue import Claim, claim, complete, heartbeat, release, should_stop
from app.settings import Settings

log = logging.getLogger("beamsense.dask")


@dataclass
class _InFlight:
    claim: Claim
    future: Any
    cancel_sent: bool = False
    frames: Any = None  # distributed.Queue of frame batches, for a realtime run with a sink


class DaskExecutor:
    def __init__(
        self,
        db: Database,
        settings: Settings,
        *,
        frame_sink: FrameSink | None = None,
    ):
        self.db = db
        self.settings = settings
        self.frame_sink = frame_sink
        self.address = str(settings.dask_scheduler)
        self.name = f"dask@{socket.gethostname()}->{self.address}"
        self.client: Any = None
        self._inflight: dict[str, _InFlight] = {}
        self._stop = threading.Event()
        self._wake = threading.Event()
        self._thread: threading.Thread | None = None
        self.reaper = Reaper(
            db, interval_s=max(0.25, min(settings.lease_s / 4, 5.0)), on_requeue=self.notify
        )

    def start(self) -> None:
        from distributed import Client

        self.client = Client(self.address, timeout=20, set_as_default=False)
        self.reaper.start()
        self._thread = threading.Thread(target=self._run, name="beamsense-dask", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._wake.set()
        self.reaper.stop()
        if self._thread is not None:
            self._thread.join(timeout=15)
        for item in list(self._inflight.values()):  # hand unfinished jobs back to the queue
            self._abandon(item)
            with self.db.transaction() as session:
                release(session, item.claim)
        self._inflight.clear()
        if self.client is not None:
            self.client.close()

    def notify(self) -> None:
        self._wake.set()

    def describe(self) -> dict[str, Any]:
        workers: list[dict[str, Any]] = []
        try:
            info = self.client.scheduler_info(n_workers=-1) if self.client else {}
            listed = info.get("workers") or {}
            # scheduler_info carries no pid in current distributed: ask the workers themselves
            pids = self.client.run(os.getpid) if self.client and listed else {}
            for address in listed:
                workers.append({"name": address, "pid": pids.get(address), "alive": True})
        except Exception as err:  # the scheduler is down: say so, do not fail /api/health
            workers.append({"name": self.address, "pid": None, "alive": False, "error": str(err)})
        return {
            "kind": "dask",
            "scheduler": self.address,
            "in_flight": len(self._inflight),
            "workers": workers,
        }

    # the dispatcher loop ---------------------------------------------------------------------
    def _run(self) -> None:
        next_beat = 0.0
        while not self._stop.is_set():
            try:
                self._fill()
                self._drain_frames()
                self._collect()
                if time.monotonic() >= next_beat:
                    self._beat()
                    next_beat = time.monotonic() + self.settings.heartbeat_s
            except Exception:
                log.exception("dask dispatcher step failed")
            self._wake.wait(0.05 if self._inflight else self.settings.poll_s)
            self._wake.clear()

    def _capacity(self) -> int:
        try:
            return sum(self.client.nthreads().values())
        except Exception:
            return 0

    def _fill(self) -> None:
        free = self._capacity() - len(self._inflight)
        for _ in range(max(0, free)):
            with self.db.transaction() as session:
                job = claim(session, worker=self.name, lease_s=self.settings.lease_s)
            if job is None:
                return
            frames = self._open_frames(job)
            future = self.client.submit(
                run_on_dask,
                job,
                frames is not None,
                key=f"beamsense-{job.token}",
                pure=False,
            )
            self._inflight[job.token] = _InFlight(job, future, frames=frames)

    def _collect(self) -> None:
        for token, item in list(self._inflight.items()):
            if not item.future.done():
                continue
            del self._inflight[token]
            self._drain(item)  # the last frames, then the queue goes
            self._close_frames(item)
            try:
                outcome = item.future.result()
            except Exception as exc:  # the task itself was lost or raised inside Dask
                outcome = completion_for_error(exc)
            with self.db.transaction() as session:
                if not complete(session, item.claim, outcome or cancelled_completion()):
                    log.warning("job %s finished after losing its lease; discarded", token)
            self._forget_event(token)

    def _open_frames(self, job: Claim) -> Any:
        """The run's frame queue, for a realtime run when there is a sink to feed; created
        before the task runs, so no batch goes into a missing queue. None on any failure (the
        run then goes ahead without live frames)."""
        if self.frame_sink is None or job.config.get("pace") != "realtime":
            return None
        try:
            from distributed import Queue

            return Queue(frames_queue_name(job.token), client=self.client)
        except Exception:
            log.exception(
                "no live frames for job %s: the frame queue could not be made", job.job_id
            )
            return None

    def _abandon(self, item: _InFlight) -> None:
        """Stop tracking a job we give up (stopping, or its lease lost): ask its task to stop
        (``future.cancel`` does not stop a task already running in a worker thread) and drop the
        frame queue."""
        from distributed import Event

        with contextlib.suppress(Exception):
            Event(cancel_event_name(item.claim.token), client=self.client).set()
        item.future.cancel()
        self._close_frames(item)

    def _drain_frames(self) -> None:
        for item in self._inflight.values():
            self._drain(item)

    def _drain(self, item: _InFlight) -> None:
        if item.frames is None or self.frame_sink is None:
            return
        try:
            batches = item.frames.get(batch=True)
        except Exception:  # the scheduler is busy or gone: frames are best effort
            return
        for batch in batches:
            for frame in batch:
                try:
                    self.frame_sink(item.claim.job_id, frame)
                except Exception:
                    log.exception("publishing a frame failed")

    def _close_frames(self, item: _InFlight) -> None:
        if item.frames is not None:
            with contextlib.suppress(Exception):
                item.frames.close()
            item.frames = None

    def _progress(self, token: str) -> tuple[float | None, float | None, str | None, str | None]:
        """(simulated time, fraction along the traversal, phase, message) the task last
        published."""
        from distributed import Variable

        try:
            t, fraction, phase, message = Variable(
                progress_variable_name(token), client=self.client
            ).get(timeout=0)
            return float(t), float(fraction), phase, message
        except Exception:  # not published yet
            return None, None, None, None

    def _beat(self) -> None:
        from distributed import Event

        progress = {token: self._progress(token) for token in self._inflight}
        with self.db.transaction() as session:
            for token, item in self._inflight.items():
                t, fraction, phase, message = progress[token]
                if not heartbeat(
                    session,
                    item.claim,
                    lease_s=self.settings.lease_s,
                    progress_s=t,
                    progress_fraction=fraction,
                    phase=phase,
                    message=message,
                ):
                    self._abandon(item)
                    continue
                if not item.cancel_sent and should_stop(session, item.claim):
                    Event(cancel_event_name(item.claim.token), client=self.client).set()
                    item.cancel_sent = True

    def _forget_event(self, token: str) -> None:
        from distributed import Event, Variable

        with contextlib.suppress(Exception):
            Event(cancel_event_name(token), client=self.client).clear()
        with contextlib.suppress(Exception):
            Variable(progress_variable_name(token), client=self.client).delete()
