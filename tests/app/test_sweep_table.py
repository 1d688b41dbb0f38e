"""A sweep's aggregate table against its definition: each run's varied and fixed parameters as
:func:`app.sweep_spec.flatten` names them in its config, then its summary figures; on SQLite and
on a real PostgreSQL server."""

from __future__ import annotations

import json

import pytest
from sqlalchemy import update

from app.models import Job, JobStatus
from app.repository import sweeps as sweeps_repo
from app.schemas.sweeps import SweepCreate
from app.sweep_spec import expand, flatten

GRID = {
    "base": {"strategy": "force_feedback", "field": {"count": 2}},
    "grid": {
        "field.seed": [1, 2],
        "oscillation.lateral_amplitude_mm": [0.0, 2.0],
        "control.tracker": ["eq7", "refined"],
    },
}


@pytest.fixture
def db_url(queue_db_url: str) -> str:
    """The conftest's ``db`` and these tests on every backend (``queue_db_url``)."""
    return queue_db_url


def test_the_table_is_each_runs_flattened_config_then_its_summary(db):
    expanded = expand(SweepCreate.model_validate(GRID), max_runs=100)
    with db.transaction() as s:
        sweep, ids = sweeps_repo.create(
            s, name="t", kind="grid", spec=GRID, expanded=expanded, max_attempts=1
        )
        sweep_id = sweep.id
        summary = {"outcome": "traversed", "energy_mj": 12.5, "mode": "roll", "k1_hat": 0.19}
        s.execute(
            update(Job)
            .where(Job.id == ids[1])
            .values(status=JobStatus.succeeded, summary_json=json.dumps(summary))
        )
        s.execute(
            update(Job).where(Job.id == ids[2]).values(status=JobStatus.failed, error="diverged")
        )
        for i, started in ((1, 1000.0), (2, 1004.0)):
            s.execute(update(Job).where(Job.id == ids[i]).values(started_at=started))
    with db.read() as s:
        sweep = sweeps_repo.get(s, sweep_id)
        columns = sweeps_repo.columns(sweep)
        table = sweeps_repo.table(s, sweep)
        starts = sweeps_repo.first_starts(s, [sweep_id, "no-such-sweep"])
    assert starts == {sweep_id: 1000.0, "no-such-sweep": None}
    assert columns[3:6] == list(GRID["grid"])  # the varied, then the fixed ones
    assert "beams.k1" in columns and "field.rows" not in columns
    assert len(table) == len(ids) == 8
    for i, (row, config) in enumerate(zip(table, expanded.configs, strict=True)):
        flat = flatten(config)
        assert row["index"] == i and row["run_id"] == ids[i]
        assert list(row) == columns
        for name in columns[3:]:
            if name not in sweeps_repo.RESULT_COLUMNS:
                assert row[name] == flat.get(name), name
    assert [r["status"] for r in table[:3]] == ["queued", "succeeded", "failed"]
    assert table[1]["energy_mj"] == 12.5 and table[1]["mode"] == "roll"
    assert table[1]["k1_hat"] == 0.19 and table[1]["sim_time_s"] is None
    assert table[0]["energy_mj"] is None and table[0]["error"] is None
    assert table[2]["error"] == "diverged" and table[1]["error"] is None


@pytest.mark.parametrize(
    ("config", "path", "value"),
    [
        ({"a": {"b": 1}}, "a.b", 1),
        ({"a": {"b": {"c": 2}}}, "a.b", None),  # not a leaf
        ({"a": {}}, "a.b", None),
        ({"a": 3}, "a.b", None),  # a leaf where a table is named
        ({"a": [1, 2]}, "a", [1, 2]),
        ({"a": None}, "a", None),
    ],
)
def test_a_parameter_is_read_as_flatten_names_it(config, path, value):
    assert sweeps_repo._at(config, path.split(".")) == value == flatten(config).get(path)


def test_the_eta_is_the_runs_left_at_the_rate_runs_have_ended():
    eta = sweeps_repo.eta_s
    assert eta(done=2, total=8, first_start=1000.0, now=1010.0) == 30.0  # 5 s a run, 6 left
    assert eta(done=0, total=8, first_start=1000.0, now=1010.0) is None  # no rate yet
    assert eta(done=3, total=8, first_start=None, now=1010.0) is None
    assert eta(done=8, total=8, first_start=1000.0, now=1010.0) is None  # over
    assert eta(done=1, total=2, first_start=1010.0, now=1000.0) == 0.0  # clocks apart
