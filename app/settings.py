"""The one settings object (docs/deployment.md). Environment variables use the prefix BEAMSENSE_."""

from __future__ import annotations

import ipaddress
import os
from typing import Literal

from pydantic import AliasChoices, Field, field_validator, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


LOOPBACK_NAMES = ("localhost", "127.0.0.1", "::1")  # the Host names a loopback API answers to


def _is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


class Settings(BaseSettings):
    """Service configuration; every field can be set as ``BEAMSENSE_<NAME>``."""

    model_config = SettingsConfigDict(
        env_prefix="BEAMSENSE_", extra="ignore", frozen=True, hide_input_in_errors=True
    )

    host: str = "127.0.0.1"
    port: int = Field(default=8000, ge=1, le=65535)
    viewer_port: int = Field(default=8080, ge=1, le=65535)
    viewer_enabled: bool = True
    database_url: str = Field(
        default="sqlite:///./var/beamsense.db",
        validation_alias=AliasChoices("BEAMSENSE_DATABASE_URL", "DATABASE_URL", "database_url"),
    )
    workers: int = Field(default_factory=_cores, ge=0, le=64)  # 0: accept and queue only
    executor: Literal["local", "dask"] = "local"
    dask_scheduler: str | None = None
    api_token: str | None = None
    # Names the API answers to besides the loopback names and `host` (docs/deployment.md#origins)
    allowed_hosts: list[str] = Field(default_factory=list)
    cors_origins: list[str] = Field(default_factory=list)  # browser origins allowed to write

    # Queue tuning: a lease must outlive several heartbeats, or a live worker loses its job.
    lease_s: float = Field(default=15.0, gt=0, le=3600)
    heartbeat_s: float = Field(default=1.0, gt=0, le=600)
    max_attempts: int = Field(default=3, ge=1, le=20)
    poll_s: float = Field(default=0.5, gt=0, le=60)
    worker_nice: int = Field(default=10, ge=0, le=19)  # batch simulations yield the CPU to the API
    max_sweep_runs: int = Field(default=2000, ge=1, le=100_000)
    warm_planner_cache: bool = True  # build the planner cache in the background at start-up
    max_body_bytes: int = Field(default=1024 * 1024, ge=1024, le=64 * 1024 * 1024)
    retention_days: float | None = Field(default=None, gt=0, le=36_500)  # None: keep every run

    @field_validator("api_token")
    @classmethod
    def _token_strong_enough(cls, value: str | None) -> str | None:
        if value is None or value == "":
            return None
        if len(value) < 16 or value.strip() != value:
            raise ValueError("must be at least 16 characters with no surrounding whitespace")
        return value

    @field_validator("database_url")
    @classmethod
    def _known_url(cls, value: str) -> str:
        if "://" not in value:
            raise ValueError(
                f"must be an SQLAlchemy URL such as sqlite:///./var/x.db, got {value!r}"
            )
        return value

    @model_validator(mode="after")
    def _safe_combination(self) -> Settings:
        if not _is_loopback(self.host) and self.api_token is None:
            raise ValueError(
                f"host={self.host!r} is not a loopback address: set BEAMSENSE_API_TOKEN so that "
                "writes need a bearer token before exposing the service"
            )
        if self.port == self.viewer_port:
            raise ValueError(f"port and viewer_port must differ, both are {self.port}")
        if self.executor == "dask" and not self.dask_scheduler:
            raise ValueError(
                "executor='dask' needs BEAMSENSE_DASK_SCHEDULER (e.g. tcp://host:8786)"
            )
        if self.lease_s < 2 * self.heartbeat_s:
            raise ValueError(
                f"lease_s ({self.lease_s}) must be at least twice heartbeat_s ({self.heartbeat_s})"
            )
        return self

    @property
    def trusted_hosts(self) -> list[str]:
        """Every Host the API accepts: the loopback names, the bound host, allowed_hosts."""
        bound = [] if self.host in ("0.0.0.0", "::") else [self.host]
        return [*LOOPBACK_NAMES, *bound, *self.allowed_hosts]

    @property
    def api_url(self) -> str:
        return f"http://{self.host}:{self.port}"
