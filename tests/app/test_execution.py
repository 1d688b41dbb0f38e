"""One attempt, as both executors make it: a run's end mapped to what the job records."""

from __future__ import annotations

import gzip
import json
import math

import pytest

from app.executors.execution import encode_result, finite, run_attempt
from app.models import AttemptOutcome, JobStatus
from sim.config import RunConfig
from sim.hooks import RunHooks
from sim.run import simulate

SHORT = RunConfig(strategy="push", time_limit_s=1.0).to_dict()


def test_a_finished_run_succeeds_with_its_summary_and_result() -> None:
    seen: list[tuple[float, float]] = []
    completion = run_attempt(
        SHORT,
        RunHooks(progress=lambda t, fraction: seen.append((t, fraction))),
        run_id="t",
        created_at=0.0,
    )
    assert completion is not None
    assert (completion.status, completion.outcome) == (
        JobStatus.succeeded,
        AttemptOutcome.succeeded,
    )
    assert completion.error is None and seen and seen[-1][0] > 0.9
    fractions = [f for _, f in seen]
    # a 1 s push run moves the body forward from its start, never past the beams
    assert fractions[0] == 0.0 and 0.0 < fractions[-1] < 1.0
    assert fractions == sorted(fractions)
    assert completion.result_gzip is not None
    raw = gzip.decompress(completion.result_gzip)
    assert len(raw) == completion.result_size
    result = json.loads(raw)
    assert result["config"] == SHORT
    assert (result["run_id"], result["created_at"]) == ("t", "1970-01-01T00:00:00+00:00")
    assert completion.summary is not None
    assert completion.summary["sim_time_s"] == result["summary"]["sim_time_s"]


def test_a_cancelled_run_records_nothing_itself() -> None:
    assert run_attempt(SHORT, RunHooks(cancelled=lambda: True), run_id="t") is None


def test_a_run_that_raises_fails_its_job_with_the_error() -> None:
    completion = run_attempt({**SHORT, "strategy": "fly"}, RunHooks(), run_id="t")
    assert completion is not None
    assert (completion.status, completion.outcome) == (JobStatus.failed, AttemptOutcome.failed)
    assert completion.error is not None and completion.error.startswith("ConfigError: ")
    assert "fly" in completion.error and completion.result_gzip is None


def test_a_stored_result_parses_to_its_json_with_non_finite_floats_as_null() -> None:
    """The stored text is standard JSON (NaN and infinities as null, as ``finite`` gives), and
    parses to the same values, every float exactly, as the standard library's encoding."""
    result = simulate(RunConfig(strategy="push", time_limit_s=1.0)).to_json()
    result["estimate"] = {"k1": math.nan, "k2": [math.inf, -math.inf, 1e-300, -0.0]}
    result["notes"] = ("tuple", 2**60, None, True, "ünïcode \u2028")
    blob, size = encode_result(result)
    raw = gzip.decompress(blob)
    assert len(raw) == size
    strict = json.loads(raw, parse_constant=lambda c: pytest.fail(f"non-standard JSON {c}"))
    expected = json.loads(json.dumps(finite(result), allow_nan=False))
    assert strict == expected
    assert strict["estimate"] == {"k1": None, "k2": [None, None, 1e-300, -0.0]}
    assert math.copysign(1.0, strict["estimate"]["k2"][3]) == -1.0
    series = strict["series"]["x_m"]
    assert series == list(result["series"]["x_m"]) and len(series) > 100
