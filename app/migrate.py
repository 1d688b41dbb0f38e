"""Run Alembic migrations programmatically (used by app.serve and the tests)."""

from __future__ import annotations

from pathlib import Path

from alembic import command
from alembic.config import Config
from sqlalchemy import create_engine, text
from sqlalchemy.engine import make_url

from app.db import ensure_sqlite_dir, init_sqlite_file

REPO_ROOT = Path(__file__).resolve().parent.parent


def alembic_config(database_url: str) -> Config:
    config = Config(str(REPO_ROOT / "alembic.ini"))
    config.set_main_option("script_location", str(REPO_ROOT / "migrations"))
    config.attributes["database_url"] = database_url
    config.attributes["configure_logging"] = False
    return config


# pg_advisory_lock key: "beamsens" in ASCII, a constant every API process agrees on.
MIGRATION_LOCK = 0x6265616D73656E73


def upgrade_to_head(database_url: str) -> None:
    """Migrate to the newest revision. Several API processes may start together on one
    PostgreSQL database: they take turns under an advisory lock, and those after the first find
    nothing to do. (SQLite: one file, migrated under its own write lock.)"""
    ensure_sqlite_dir(database_url)
    init_sqlite_file(database_url)
    if make_url(database_url).get_backend_name() != "postgresql":
        command.upgrade(alembic_config(database_url), "head")
        return
    engine = create_engine(database_url)
    try:
        with engine.connect() as lock:
            lock.execute(text("SELECT pg_advisory_lock(:key)"), {"key": MIGRATION_LOCK})
            try:
                command.upgrade(alembic_config(database_url), "head")
            finally:
                lock.execute(text("SELECT pg_advisory_unlock(:key)"), {"key": MIGRATION_LOCK})
    finally:
        engine.dispose()
