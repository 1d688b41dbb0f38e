"""One attempt, as both executors make it: a run's end mapped to what the job records."""

from __future__ import annotations

import gzip
import json

from app.executors.execution import run_attempt
from app.models import AttemptOutcome, JobStatus
from sim.config import RunConfig
from sim.hooks import RunHooks

SHORT = RunConfig(strategy="push", time_limit_s=1.0).to_dict()


def test_a_finished_run_succeeds_with_its_summary_and_result() -> None:
    seen: list[float] = []
    completion = run_attempt(SHORT, RunHooks(progress=seen.append), name="t")
    assert completion is not None
    assert (completion.status, completion.outcome) == (
        JobStatus.succeeded,
        AttemptOutcome.succeeded,
    )
    assert completion.error is None and seen and seen[-1] > 0.9
    assert completion.result_gzip is not None
    raw = gzip.decompress(completion.result_gzip)
    assert len(raw) == completion.result_size
    result = json.loads(raw)
    assert result["config"] == SHORT
    assert completion.summary is not None
    assert completion.summary["sim_time_s"] == result["summary"]["sim_time_s"]


def test_a_cancelled_run_records_nothing_itself() -> None:
    assert run_attempt(SHORT, RunHooks(cancelled=lambda: True), name="t") is None


def test_a_run_that_raises_fails_its_job_with_the_error() -> None:
    completion = run_attempt({**SHORT, "strategy": "fly"}, RunHooks(), name="t")
    assert completion is not None
    assert (completion.status, completion.outcome) == (JobStatus.failed, AttemptOutcome.failed)
    assert completion.error is not None and completion.error.startswith("ConfigError: ")
    assert "fly" in completion.error and completion.result_gzip is None
