"""Database engine, sessions and the transaction lifecycle (the one place that owns it).

* :func:`make_engine` builds an engine from a URL. SQLite gets ``journal_mode=WAL``,
  ``foreign_keys=ON`` and a busy timeout on every new connection (a connect event), so the
  embedded database behaves like a server one for referential integrity and concurrent readers.
* :func:`make_sessionmaker` gives sessions that do not expire objects on commit.
* :func:`session_scope` is the unit of work for scripts and the CLI: commit on success, roll back
  on any exception, always close.
* :func:`get_session` / :data:`SessionDep` do the same for a FastAPI request (committed before
  the response leaves, so a failed commit is never reported as success), using the session
  factory stored on ``app.state`` by :func:`app.main.create_app` (no module-level engine, so
  tests run apps against different databases side by side).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any

from fastapi import Depends, Request
from sqlalchemy import Engine, create_engine, event
from sqlalchemy.engine import URL, make_url
from sqlalchemy.orm import Session, sessionmaker

SQLITE_BUSY_TIMEOUT_MS = 10_000


def _sqlite_pragmas(dbapi_connection: Any, _record: Any) -> None:
    cursor = dbapi_connection.cursor()
    try:
        cursor.execute("PRAGMA foreign_keys=ON")
        cursor.execute(f"PRAGMA busy_timeout={SQLITE_BUSY_TIMEOUT_MS}")
        cursor.execute("PRAGMA journal_mode=WAL")
        cursor.execute("PRAGMA synchronous=NORMAL")
    finally:
        cursor.close()


def sqlite_file(url: URL) -> Path | None:
    """The file of a file-backed SQLite URL, or None (in-memory SQLite, other backends)."""
    if url.get_backend_name() != "sqlite":
        return None
    database = url.database
    if not database or database == ":memory:" or database.startswith("file:"):
        return None
    return Path(database)


def make_engine(database_url: str | URL, *, echo: bool = False) -> Engine:
    """An engine for ``database_url``; creates the parent directory of a SQLite file."""
    url = make_url(database_url)
    kwargs: dict[str, Any] = {"echo": echo}
    if url.get_backend_name() == "sqlite":
        path = sqlite_file(url)
        if path is not None:
            path.parent.mkdir(parents=True, exist_ok=True)
        kwargs["connect_args"] = {"check_same_thread": False}
    else:
        kwargs["pool_pre_ping"] = True
    engine = create_engine(url, **kwargs)
    if url.get_backend_name() == "sqlite":
        event.listen(engine, "connect", _sqlite_pragmas)
    return engine


def make_sessionmaker(engine: Engine) -> sessionmaker[Session]:
    """Session factory bound to ``engine``; loaded objects stay usable after commit."""
    return sessionmaker(bind=engine, expire_on_commit=False)


@contextmanager
def session_scope(factory: sessionmaker[Session]) -> Iterator[Session]:
    """One unit of work: yields a session, commits if the block succeeds, else rolls back."""
    session = factory()
    try:
        yield session
        session.commit()
    except BaseException:
        session.rollback()
        raise
    finally:
        session.close()


def get_session(request: Request) -> Iterator[Session]:
    """FastAPI dependency: a session for one request, committed when the handler returns."""
    factory: sessionmaker[Session] = request.app.state.sessionmaker
    with session_scope(factory) as session:
        yield session


#: ``scope="function"``: the commit runs when the route function returns and BEFORE the response
#: is sent, so a failing commit becomes an error answer instead of a 200 for lost data.
SessionDep = Annotated[Session, Depends(get_session, scope="function")]
