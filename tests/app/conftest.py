"""Fixtures: a migrated temporary SQLite file, and a real uvicorn server in a subprocess."""

from __future__ import annotations

import pytest
from live_server import ServerProcess, free_port

from app.db import Database
from app.migrate import upgrade_to_head
from tests.postgres_server import PostgresServer


@pytest.fixture(scope="session")
def postgres():
    """One throwaway PostgreSQL server for the session (tests.postgres_server)."""
    server = PostgresServer()
    server.start()
    yield server
    server.stop()


@pytest.fixture
def db_url(tmp_path) -> str:
    url = f"sqlite:///{tmp_path / 'beamsense.db'}"
    upgrade_to_head(url)
    return url


@pytest.fixture(params=["sqlite", "postgresql"])
def queue_db_url(request, tmp_path) -> str:
    """A migrated database of each supported backend: the queue's tests run on both."""
    if request.param == "sqlite":
        url = f"sqlite:///{tmp_path / 'beamsense.db'}"
    else:
        url = request.getfixturevalue("postgres").new_database()
    upgrade_to_head(url)
    return url


@pytest.fixture
def db(db_url):
    database = Database.connect(db_url)
    yield database
    database.dispose()


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    """One server with two real workers, shared by a module's tests."""
    tmp = tmp_path_factory.mktemp("server")
    proc = ServerProcess(
        database_url=f"sqlite:///{tmp / 'beamsense.db'}", port=free_port(), workers=2
    )
    proc.start()
    yield proc
    proc.stop()
