"""ORM models: the job queue (jobs, attempts), stored results, sweeps and idempotency keys.

Timestamps are Unix seconds (float) so lease arithmetic is plain comparison on every backend;
the API schemas turn them into ISO datetimes.
"""

from __future__ import annotations

import enum

from sqlalchemy import (
    Boolean,
    Float,
    ForeignKey,
    Index,
    Integer,
    LargeBinary,
    String,
    Text,
)
from sqlalchemy import Enum as SAEnum
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column


class Base(DeclarativeBase):
    pass


class JobStatus(enum.StrEnum):
    queued = "queued"
    running = "running"
    succeeded = "succeeded"
    failed = "failed"
    cancelled = "cancelled"

    @property
    def terminal(self) -> bool:
        return self in TERMINAL


TERMINAL = frozenset({JobStatus.succeeded, JobStatus.failed, JobStatus.cancelled})


class AttemptOutcome(enum.StrEnum):
    running = "running"
    succeeded = "succeeded"
    failed = "failed"  # the simulation failed or raised; recorded, not retried
    cancelled = "cancelled"
    expired = "expired"  # lease ran out (worker killed or hung); the job was re-queued or failed
    released = "released"  # handed back on shutdown; does not count against the attempt cap
    stale = "stale"  # finished after losing its lease; its result was discarded


def _enum(cls: type[enum.Enum], name: str) -> SAEnum:
    return SAEnum(cls, name=name, native_enum=False, length=16, validate_strings=True)


class Sweep(Base):
    __tablename__ = "sweeps"

    id: Mapped[str] = mapped_column(String(32), primary_key=True)
    name: Mapped[str | None] = mapped_column(String(200))
    kind: Mapped[str] = mapped_column(String(16))  # grid | list | study
    spec_json: Mapped[str] = mapped_column(Text)
    varied_json: Mapped[str] = mapped_column(Text)  # the config paths that vary, in order
    n_runs: Mapped[int] = mapped_column(Integer)
    created_at: Mapped[float] = mapped_column(Float)


class Job(Base):
    """One simulation run and its place in the queue."""

    __tablename__ = "jobs"

    id: Mapped[str] = mapped_column(String(32), primary_key=True)
    status: Mapped[JobStatus] = mapped_column(_enum(JobStatus, "job_status"))
    config_json: Mapped[str] = mapped_column(Text)
    strategy: Mapped[str] = mapped_column(String(32))
    pace: Mapped[str] = mapped_column(String(16))
    time_limit_s: Mapped[float] = mapped_column(Float)
    sweep_id: Mapped[str | None] = mapped_column(ForeignKey("sweeps.id", ondelete="CASCADE"))
    sweep_index: Mapped[int | None] = mapped_column(Integer)
    created_at: Mapped[float] = mapped_column(Float)
    seq: Mapped[int] = mapped_column(Integer)  # order within one submission (FIFO tie-break)
    started_at: Mapped[float | None] = mapped_column(Float)
    finished_at: Mapped[float | None] = mapped_column(Float)

    # Queue state. lease_token is the current attempt's id: the fence every write checks.
    attempts: Mapped[int] = mapped_column(Integer, default=0)  # counted against max_attempts
    max_attempts: Mapped[int] = mapped_column(Integer)
    lease_token: Mapped[str | None] = mapped_column(String(32))
    lease_expires_at: Mapped[float | None] = mapped_column(Float)
    cancel_requested: Mapped[bool] = mapped_column(Boolean, default=False)
    progress_s: Mapped[float] = mapped_column(Float, default=0.0)  # simulated time reached
    progress_fraction: Mapped[float] = mapped_column(Float, default=0.0)  # along the traversal
    # What a running attempt is doing (sim.hooks.PHASES; None: simulating) and why it stalls
    progress_phase: Mapped[str | None] = mapped_column(String(32))
    progress_message: Mapped[str | None] = mapped_column(Text)
    error: Mapped[str | None] = mapped_column(Text)

    # Summary columns for filtering and sweep tables (RunResult.summary()).
    outcome: Mapped[str | None] = mapped_column(String(16))
    energy_mj: Mapped[float | None] = mapped_column(Float)
    sim_time_s: Mapped[float | None] = mapped_column(Float)
    wall_s: Mapped[float | None] = mapped_column(Float)
    mode: Mapped[str | None] = mapped_column(String(16))
    summary_json: Mapped[str | None] = mapped_column(Text)

    __table_args__ = (
        Index("ix_jobs_status_created", "status", "created_at", "seq"),
        Index("ix_jobs_strategy", "strategy"),
        Index("ix_jobs_sweep", "sweep_id", "sweep_index"),
        Index("ix_jobs_created", "created_at"),
    )


class Attempt(Base):
    """One claim of a job by a worker (rq's "execution"): who, when, last heartbeat, how it ended."""

    __tablename__ = "attempts"

    id: Mapped[str] = mapped_column(String(32), primary_key=True)  # the lease token
    job_id: Mapped[str] = mapped_column(ForeignKey("jobs.id", ondelete="CASCADE"), index=True)
    number: Mapped[int] = mapped_column(Integer)  # 1-based, in claim order
    worker: Mapped[str] = mapped_column(String(200))
    started_at: Mapped[float] = mapped_column(Float)
    heartbeat_at: Mapped[float] = mapped_column(Float)
    finished_at: Mapped[float | None] = mapped_column(Float)
    outcome: Mapped[AttemptOutcome] = mapped_column(_enum(AttemptOutcome, "attempt_outcome"))
    error: Mapped[str | None] = mapped_column(Text)


class Result(Base):
    """The full result JSON, gzip-compressed (served as is to gzip-capable clients).

    Written once, in the same transaction as the fenced completion of the attempt holding the lease.
    """

    __tablename__ = "results"

    job_id: Mapped[str] = mapped_column(ForeignKey("jobs.id", ondelete="CASCADE"), primary_key=True)
    attempt_id: Mapped[str] = mapped_column(String(32))
    json_gzip: Mapped[bytes] = mapped_column(LargeBinary)
    size_bytes: Mapped[int] = mapped_column(Integer)  # uncompressed
    created_at: Mapped[float] = mapped_column(Float)


class IdempotencyKey(Base):
    __tablename__ = "idempotency_keys"

    scope: Mapped[str] = mapped_column(String(16), primary_key=True)  # runs | sweeps
    key: Mapped[str] = mapped_column(String(200), primary_key=True)
    request_sha256: Mapped[str] = mapped_column(String(64))
    resource_id: Mapped[str] = mapped_column(String(32))
    created_at: Mapped[float] = mapped_column(Float)
