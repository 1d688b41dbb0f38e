"""Engine and session factories (made in the lifespan or a worker, never at import time).

SQLite runs in WAL mode with a busy timeout, so readers never block the single writer and writers
queue instead of failing. Write transactions start with ``BEGIN IMMEDIATE``: taking the write lock
up front means a read-then-write transaction cannot hit SQLITE_BUSY halfway (a deferred WAL reader
cannot upgrade once another writer has committed). Durability: the API process uses
``synchronous=FULL``, so a 202 for a submission survives power loss; worker processes use
``synchronous=NORMAL`` (safe with WAL against process crashes), because a claim, heartbeat or
completion lost to a power cut is recovered by the lease machinery: the job simply runs again.
"""

from __future__ import annotations

import random
import sqlite3
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from sqlalchemy import Connection, Engine, create_engine, event
from sqlalchemy.engine import make_url
from sqlalchemy.orm import Session, sessionmaker
from sqlalchemy.pool import ConnectionPoolEntry

Synchronous = Literal["FULL", "NORMAL"]
BUSY_TIMEOUT_MS = 10_000


def is_sqlite(url: str) -> bool:
    return make_url(url).get_backend_name() == "sqlite"


def sqlite_path(url: str) -> Path | None:
    """The file of a file-backed SQLite URL, else None."""
    parsed = make_url(url)
    if parsed.get_backend_name() == "sqlite" and parsed.database not in (None, "", ":memory:"):
        return Path(parsed.database).expanduser()
    return None


def ensure_sqlite_dir(url: str) -> None:
    """Create the directory of a file-backed SQLite URL (``./var`` by default)."""
    path = sqlite_path(url)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)


def init_sqlite_file(url: str) -> None:
    """A new SQLite file starts in ``auto_vacuum=INCREMENTAL``, which SQLite allows only before
    the first table: pages freed by deleting runs can then be given back to the file system
    (:meth:`Database.reclaim`). An existing file keeps its mode (``VACUUM`` would convert it)."""
    path = sqlite_path(url)
    if path is None or (path.exists() and path.stat().st_size > 0):
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    con = sqlite3.connect(path, isolation_level=None)
    try:
        con.execute("PRAGMA auto_vacuum=INCREMENTAL")
        con.execute("VACUUM")  # writes the header, so the mode is kept
    finally:
        con.close()


def make_engine(
    url: str, *, synchronous: Synchronous = "FULL", autocheckpoint_pages: int = 1000
) -> Engine:
    if not is_sqlite(url):
        return create_engine(url, pool_pre_ping=True)
    ensure_sqlite_dir(url)
    engine = create_engine(url, connect_args={"check_same_thread": False, "timeout": 10})

    @event.listens_for(engine, "connect")
    def _on_connect(dbapi_connection: sqlite3.Connection, _record: ConnectionPoolEntry) -> None:
        # Take transaction control from the sqlite3 module so BEGIN is ours (see _on_begin).
        dbapi_connection.isolation_level = None
        cursor = dbapi_connection.cursor()
        cursor.execute("PRAGMA journal_mode=WAL")
        cursor.execute(f"PRAGMA busy_timeout={BUSY_TIMEOUT_MS}")
        cursor.execute(f"PRAGMA synchronous={synchronous}")
        cursor.execute(f"PRAGMA wal_autocheckpoint={int(autocheckpoint_pages)}")
        cursor.execute("PRAGMA foreign_keys=ON")
        cursor.close()

    @event.listens_for(engine, "begin")
    def _on_begin(conn: Connection) -> None:
        if conn.get_execution_options().get("sqlite_begin") == "IMMEDIATE":
            dbapi_connection = conn.connection.dbapi_connection
            assert isinstance(dbapi_connection, sqlite3.Connection)  # an SQLite engine's
            begin_immediate(dbapi_connection)
        else:
            conn.exec_driver_sql("BEGIN")

    return engine


def begin_immediate(dbapi_connection: sqlite3.Connection) -> None:
    """BEGIN IMMEDIATE, waiting for the write lock in short, fine steps.

    SQLite's own busy handler backs off in coarse steps (1, 2, 5, 10, 15, 20, 25 ... 100 ms), so a
    writer that finds the lock held for 1 ms may sleep 50 ms. Writes here are short, so we poll
    in sub-millisecond to 2 ms steps instead, with the same overall timeout."""
    deadline = time.monotonic() + BUSY_TIMEOUT_MS / 1000
    delay = 0.0002
    dbapi_connection.execute("PRAGMA busy_timeout=0")
    try:
        while True:
            try:
                dbapi_connection.execute("BEGIN IMMEDIATE")
                return
            except sqlite3.OperationalError as err:
                if "locked" not in str(err) or time.monotonic() > deadline:
                    raise
            time.sleep(delay * (0.5 + random.random()))
            delay = min(delay * 2, 0.002)
    finally:
        dbapi_connection.execute(f"PRAGMA busy_timeout={BUSY_TIMEOUT_MS}")


@dataclass(frozen=True)
class Database:
    """An engine with two session factories: ``read`` (deferred) and ``write`` (immediate)."""

    engine: Engine
    read: sessionmaker[Session]
    write: sessionmaker[Session]

    @classmethod
    def connect(cls, url: str, *, synchronous: Synchronous = "FULL") -> Database:
        # Checkpoints (copying the WAL back into the database file, with fsyncs) are left to the
        # workers' connections where there are any: the API's threshold is 10x higher, so
        # submissions rarely pay for one, and the WAL stays bounded even with no workers.
        pages = 10_000 if synchronous == "FULL" else 1000
        engine = make_engine(url, synchronous=synchronous, autocheckpoint_pages=pages)
        writer = engine.execution_options(sqlite_begin="IMMEDIATE")
        return cls(
            engine=engine,
            read=sessionmaker(engine, expire_on_commit=False),
            write=sessionmaker(writer, expire_on_commit=False),
        )

    @contextmanager
    def transaction(self) -> Iterator[Session]:
        """A write session inside one transaction, committed on success."""
        with self.write() as session, session.begin():
            yield session

    def reclaim(self) -> None:
        """Give pages freed by deletes back to the file system: SQLite's incremental vacuum (a
        database created here is in that mode) and a truncating WAL checkpoint; PostgreSQL's
        autovacuum does this by itself."""
        if self.engine.dialect.name != "sqlite":
            return
        raw = self.engine.raw_connection()
        try:
            cursor = raw.cursor()
            # executescript steps the pragma to its end; execute() would free a single page
            cursor.executescript("PRAGMA incremental_vacuum;")
            cursor.execute("PRAGMA wal_checkpoint(TRUNCATE)")
            cursor.fetchall()
            cursor.close()
        finally:
            raw.close()

    def dispose(self) -> None:
        self.engine.dispose()
