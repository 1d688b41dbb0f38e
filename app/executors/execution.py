"""Turning a claimed job into a simulate() call and its outcome into a Completion.

Shared by the local worker processes and the Dask task, so both record results the same way.
"""

from __future__ import annotations

import gzip
import importlib
import json
import math
import time
import traceback
from collections.abc import Callable
from typing import Any

from app.jobqueue import Completion
from app.models import AttemptOutcome, JobStatus

Runner = Callable[..., Any]  # simulate(config, *, hooks) -> RunResult
DEFAULT_RUNNER = "sim.run:simulate"


def load_runner(path: str = DEFAULT_RUNNER) -> Runner:
    module, _, name = path.partition(":")
    return getattr(importlib.import_module(module), name)  # type: ignore[no-any-return]


def finite(obj: Any) -> Any:
    """A copy with NaN/inf floats as None, so the stored JSON is standard JSON."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: finite(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [finite(v) for v in obj]
    return obj


def encode_result(result_json: dict[str, Any]) -> tuple[bytes, int]:
    """Result JSON -> (gzip bytes, uncompressed size)."""
    try:
        raw = json.dumps(result_json, allow_nan=False, separators=(",", ":")).encode()
    except ValueError:
        raw = json.dumps(finite(result_json), allow_nan=False, separators=(",", ":")).encode()
    return gzip.compress(raw, compresslevel=6, mtime=0), len(raw)


def completion_for(result: Any) -> Completion:
    """A RunResult -> what the job records. A diverged run (outcome "failed") fails the job."""
    summary = finite(result.summary())
    blob, size = encode_result(result.to_json())
    if result.outcome == "failed":
        return Completion(
            status=JobStatus.failed,
            outcome=AttemptOutcome.failed,
            error=f"simulation failed: {result.reason}",
            summary=summary,
            result_gzip=blob,
            result_size=size,
        )
    return Completion(
        status=JobStatus.succeeded,
        outcome=AttemptOutcome.succeeded,
        summary=summary,
        result_gzip=blob,
        result_size=size,
    )


def completion_for_error(exc: BaseException) -> Completion:
    """simulate() raised: record the error (deterministic, so not retried)."""
    tail = "".join(traceback.format_exception(exc, limit=-4))[-4000:]
    return Completion(
        status=JobStatus.failed,
        outcome=AttemptOutcome.failed,
        error=f"{type(exc).__name__}: {exc}\n{tail}",
    )


def cancelled_completion() -> Completion:
    return Completion(
        status=JobStatus.cancelled, outcome=AttemptOutcome.cancelled, error="cancelled"
    )


class Throttled:
    """Call ``check`` at most every ``interval_s`` of wall time; remember the last answer.

    hooks.cancelled is polled every 0.1 s of *simulated* time, which in fast pace is far more
    often than the database needs to be asked."""

    def __init__(self, check: Callable[[], bool], interval_s: float = 0.25):
        self.check = check
        self.interval_s = interval_s
        self._next = 0.0
        self._answer = False

    def __call__(self) -> bool:
        now = time.monotonic()
        if not self._answer and now >= self._next:
            self._next = now + self.interval_s
            self._answer = bool(self.check())
        return self._answer
