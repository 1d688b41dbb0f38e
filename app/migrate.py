"""Run Alembic migrations programmatically (used by app.serve and the tests)."""

from __future__ import annotations

from pathlib import Path

from alembic import command
from alembic.config import Config

from app.db import ensure_sqlite_dir, init_sqlite_file

REPO_ROOT = Path(__file__).resolve().parent.parent


def alembic_config(database_url: str) -> Config:
    config = Config(str(REPO_ROOT / "alembic.ini"))
    config.set_main_option("script_location", str(REPO_ROOT / "migrations"))
    config.attributes["database_url"] = database_url
    config.attributes["configure_logging"] = False
    return config


def upgrade_to_head(database_url: str) -> None:
    ensure_sqlite_dir(database_url)
    init_sqlite_file(database_url)
    command.upgrade(alembic_config(database_url), "head")
