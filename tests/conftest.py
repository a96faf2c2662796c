"""Shared fixtures: real databases (SQLite and PostgreSQL), the web app, a live uvicorn server.

Database backends
-----------------
``db`` (function scope) is parametrized over the available backends: ``sqlite`` always, and
``postgresql`` when ``ROBOBARISTA_TEST_POSTGRES_URL`` is set (for example
``postgresql+psycopg://postgres@127.0.0.1:5432/test``). A test that takes ``db`` runs once per
backend (ids ``[sqlite]`` / ``[postgresql]``) and gets an empty database migrated to Alembic
``head`` -- the real migrations, never ``create_all``:

* SQLite: the migrations run once per test session into a template file; each test gets a copy
  in its own ``tmp_path`` (WAL and foreign keys on, as in production).
* PostgreSQL: each test module gets its own schema (``t_<module>_<random>``), migrated once;
  each test starts by truncating every table of that schema. ``db.url`` carries
  ``options=-csearch_path=<schema>``, so any engine or process given that URL (a uvicorn server,
  a CLI subprocess) sees exactly that schema. The schema is dropped after the module.
* Under ``CI=true`` an unreachable PostgreSQL fails the tests instead of skipping them.

Use ``sqlite_db`` for a test that needs a database but has nothing backend-specific to prove.

``db`` is a :class:`TestDatabase`: ``.backend``, ``.url``, ``.engine``, ``.sessionmaker``,
``.session()`` (a context manager committing at the end), ``.reset()`` (empty it again),
``.settings(**overrides)`` (a
:class:`app.core.settings.Settings` for this database, data in ``tmp_path/data``),
``.count(Model)`` and ``.table_rows()``.

Web app and live server
-----------------------
* ``settings``: ``db.settings()`` (env ``test``, migrations already done).
* ``client``: a ``fastapi.testclient.TestClient`` over ``create_app(settings)``, lifespan run;
  the test fails if any request reached the catch-all 500 handler.
* ``serve_app``: a factory ``serve_app(app) -> base_url`` that runs a REAL uvicorn server for any
  ASGI app on a free 127.0.0.1 port in a background thread (stopped at teardown). Browser tests
  use it as ``base = serve_app(create_app(db.settings()))``.
* ``live_server``: ``serve_app(create_app(settings))`` ready-made: a :class:`LiveServer` with
  ``.url`` (``http://127.0.0.1:PORT``), ``.db``, ``.settings`` and ``.app``.

Data
----
``make_dataset(n_objects=2, ...)`` builds a small, fully valid ``ml.dataset.Dataset`` by hand
(clouds, part frames, articulations, a mesh, manuals, expert and crowd demonstrations with
workers and meta) for tests that must not depend on the synthetic generator.
``seed_db(ds=None)`` imports a dataset (default ``make_dataset()``) into ``db`` with the real
importer, blobs under ``db.settings().blobs_dir``, and returns the dataset.
"""

from __future__ import annotations

import logging
import os
import re
import secrets
import shutil
import socket
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from sqlalchemy import Engine, MetaData, create_engine, func, inspect, select, text
from sqlalchemy.engine import make_url
from sqlalchemy.exc import OperationalError
from sqlalchemy.orm import Session, sessionmaker

from app.core.db import make_engine, make_sessionmaker, session_scope
from app.core.migrate import upgrade
from app.core.settings import Settings

POSTGRES_URL = os.environ.get("ROBOBARISTA_TEST_POSTGRES_URL", "").strip()
IN_CI = os.environ.get("CI", "").lower() in {"1", "true", "yes"}
BACKENDS = [pytest.param("sqlite", id="sqlite")]
if POSTGRES_URL:
    BACKENDS.append(pytest.param("postgresql", id="postgresql", marks=pytest.mark.postgres))


@dataclass
class TestDatabase:
    """One empty, migrated database for one test (see the module docstring)."""

    __test__ = False  # not a test class

    backend: str
    url: str
    engine: Engine
    sessionmaker: sessionmaker[Session]
    tmp_path: Path
    _reset: Callable[[], None]

    def reset(self) -> None:
        """Empty the database again (a fresh copy of the migrated template / a cleaned schema)."""
        self._reset()

    @contextmanager
    def session(self) -> Iterator[Session]:
        """A unit of work: commits when the block ends, rolls back on error."""
        with session_scope(self.sessionmaker) as session:
            yield session

    def settings(self, **overrides: Any) -> Settings:
        """Settings for this database; blobs under ``tmp_path/data`` unless overridden."""
        values: dict[str, Any] = {
            "env": "test",
            "database_url": self.url,
            "data_dir": self.tmp_path / "data",
            "migrate_on_startup": True,
        }
        values.update(overrides)
        return Settings(**values)

    def count(self, model: Any) -> int:
        with self.session() as session:
            return int(session.scalar(select(func.count()).select_from(model)) or 0)

    def table_rows(self, *, skip: tuple[str, ...] = ("alembic_version",)) -> dict[str, int]:
        """Row count of every table (to prove that something left nothing behind)."""
        names = [n for n in inspect(self.engine).get_table_names() if n not in skip]
        with self.engine.connect() as conn:
            return {
                n: int(conn.execute(text(f'SELECT COUNT(*) FROM "{n}"')).scalar_one())
                for n in sorted(names)
            }


# --------------------------------------------------------------------------------------------
# SQLite: one migrated template per session, copied per test.


@pytest.fixture(scope="session")
def _sqlite_template(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("sqlite-template") / "template.sqlite3"
    upgrade(f"sqlite:///{path}")
    engine = make_engine(f"sqlite:///{path}")
    with engine.connect() as conn:
        conn.exec_driver_sql("PRAGMA wal_checkpoint(TRUNCATE)")
    engine.dispose()
    return path


def _sqlite_db(template: Path, tmp_path: Path) -> TestDatabase:
    path = tmp_path / "test.sqlite3"
    url = f"sqlite:///{path}"
    engine = make_engine(url)

    def reset() -> None:
        engine.dispose()
        for suffix in ("-wal", "-shm"):
            Path(f"{path}{suffix}").unlink(missing_ok=True)
        shutil.copyfile(template, path)

    reset()
    return TestDatabase("sqlite", url, engine, make_sessionmaker(engine), tmp_path, reset)


# --------------------------------------------------------------------------------------------
# PostgreSQL: one schema per module, truncated per test.


def _with_search_path(url: str, schema: str) -> str:
    parsed = make_url(url)
    return parsed.update_query_dict({"options": f"-csearch_path={schema}"}).render_as_string(
        hide_password=False
    )


@pytest.fixture(scope="module")
def _pg_schema(request: pytest.FixtureRequest) -> Iterator[str]:
    if not POSTGRES_URL:
        pytest.skip("ROBOBARISTA_TEST_POSTGRES_URL is not set")
    admin = create_engine(POSTGRES_URL, isolation_level="AUTOCOMMIT")
    module = re.sub(r"[^a-z0-9]+", "_", request.module.__name__.rsplit(".", 1)[-1].lower())
    schema = f"t_{module[:40]}_{secrets.token_hex(4)}"
    try:
        with admin.connect() as conn:
            conn.execute(text(f'CREATE SCHEMA "{schema}"'))
    except OperationalError as exc:
        admin.dispose()
        message = f"PostgreSQL at {POSTGRES_URL} is unreachable: {exc.orig}"
        if IN_CI:
            pytest.fail(message + " (CI=true: this is a failure, not a skip)")
        pytest.skip(message)
    url = _with_search_path(POSTGRES_URL, schema)
    try:
        upgrade(url)
        yield url
    finally:
        with admin.connect() as conn:
            conn.execute(text(f'DROP SCHEMA IF EXISTS "{schema}" CASCADE'))
        admin.dispose()


_PG_CLEANUP: dict[str, str] = {}


def _pg_cleanup_sql(engine: Engine, url: str) -> str:
    """DELETE every table child-first and restart the id sequences (much faster than TRUNCATE
    on a dozen tiny tables); computed once per schema."""
    if url not in _PG_CLEANUP:
        meta = MetaData()
        meta.reflect(engine)
        tables = [t.name for t in reversed(meta.sorted_tables) if t.name != "alembic_version"]
        with engine.connect() as conn:
            schema = conn.execute(text("SELECT current_schema()")).scalar_one()
            sequences = conn.execute(
                text("SELECT sequencename FROM pg_sequences WHERE schemaname = :s"), {"s": schema}
            ).scalars()
            restarts = [f'ALTER SEQUENCE "{q}" RESTART WITH 1' for q in sequences]
        _PG_CLEANUP[url] = "; ".join([f'DELETE FROM "{n}"' for n in tables] + restarts)
    return _PG_CLEANUP[url]


def _pg_db(url: str, tmp_path: Path) -> TestDatabase:
    engine = make_engine(url)

    def reset() -> None:
        with engine.begin() as conn:
            conn.exec_driver_sql(_pg_cleanup_sql(engine, url))

    reset()
    return TestDatabase("postgresql", url, engine, make_sessionmaker(engine), tmp_path, reset)


@pytest.fixture(params=BACKENDS)
def db(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[TestDatabase]:
    """An empty database at Alembic head, once per available backend."""
    if request.param == "sqlite":
        database = _sqlite_db(request.getfixturevalue("_sqlite_template"), tmp_path)
    else:
        database = _pg_db(request.getfixturevalue("_pg_schema"), tmp_path)
    try:
        yield database
    finally:
        database.engine.dispose()


@pytest.fixture
def sqlite_db(_sqlite_template: Path, tmp_path: Path) -> Iterator[TestDatabase]:
    """An empty migrated SQLite database (for tests with nothing backend-specific)."""
    database = _sqlite_db(_sqlite_template, tmp_path)
    try:
        yield database
    finally:
        database.engine.dispose()


# --------------------------------------------------------------------------------------------
# Web app, live server.


@pytest.fixture
def settings(db: TestDatabase) -> Settings:
    return db.settings()


class _Records(logging.Handler):
    def __init__(self) -> None:
        super().__init__(level=logging.ERROR)
        self.records: list[logging.LogRecord] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.records.append(record)


@pytest.fixture
def client(settings: Settings) -> Iterator[Any]:
    """TestClient over ``create_app(settings)``; fails the test if a route hit the 500 handler."""
    from fastapi.testclient import TestClient

    from app.main import create_app

    catcher = _Records()
    errors_log = logging.getLogger("app.errors")
    errors_log.addHandler(catcher)
    try:
        with TestClient(create_app(settings), raise_server_exceptions=True) as test_client:
            yield test_client
    finally:
        errors_log.removeHandler(catcher)
    assert not catcher.records, f"a route reached the 500 handler: {catcher.records[0].msg}"


def _free_socket() -> socket.socket:
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    sock.bind(("127.0.0.1", 0))
    return sock


@pytest.fixture
def serve_app() -> Iterator[Callable[[Any], str]]:
    """``serve_app(app) -> "http://127.0.0.1:PORT"``: a real uvicorn server for the test."""
    import uvicorn

    running: list[tuple[uvicorn.Server, threading.Thread, socket.socket]] = []

    def start(app: Any) -> str:
        sock = _free_socket()
        port = sock.getsockname()[1]
        config = uvicorn.Config(app, log_level="warning", lifespan="on", access_log=False)
        server = uvicorn.Server(config)
        thread = threading.Thread(
            target=server.run, kwargs={"sockets": [sock]}, daemon=True, name=f"uvicorn-{port}"
        )
        thread.start()
        deadline = time.monotonic() + 30
        while not server.started:
            if not thread.is_alive():
                raise RuntimeError("uvicorn exited during start-up (see the log above)")
            if time.monotonic() > deadline:
                raise RuntimeError("uvicorn did not start within 30 s")
            time.sleep(0.02)
        running.append((server, thread, sock))
        return f"http://127.0.0.1:{port}"

    yield start
    for server, thread, sock in running:
        server.should_exit = True
        thread.join(timeout=10)
        sock.close()


@dataclass
class LiveServer:
    url: str
    db: TestDatabase
    settings: Settings
    app: Any


@pytest.fixture
def live_server(
    db: TestDatabase, settings: Settings, serve_app: Callable[[Any], str]
) -> LiveServer:
    """The platform served by a real uvicorn on a free port, against ``db``."""
    from app.main import create_app

    app = create_app(settings)
    return LiveServer(url=serve_app(app), db=db, settings=settings, app=app)


# --------------------------------------------------------------------------------------------
# A small hand-made dataset.


def _quat_about_z(angle: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, float(np.sin(angle / 2)), float(np.cos(angle / 2)))


def build_dataset(
    n_objects: int = 2,
    parts_per_object: int = 2,
    demos_per_instruction: int = 2,
    points: int = 50,
    seed: int = 0,
) -> Any:
    """A valid :class:`ml.dataset.Dataset` with every optional field exercised somewhere."""
    from ml.dataset import (
        Articulation,
        Cloud,
        Dataset,
        DemonstrationRec,
        InstructionRec,
        ObjectRec,
        PartRec,
    )

    rng = np.random.default_rng(seed)
    clouds: dict[str, Cloud] = {}
    objects, parts, instructions, demos = [], [], [], []
    meshes: dict[str, bytes] = {}
    labels = ["knob", "lever", "nozzle", None]
    workers = ["w-alice", "prolific:5f3c", None]
    for i in range(n_objects):
        okey = f"obj{i:03d}"
        cloud = f"clouds/{okey}.ply"
        clouds[cloud] = Cloud(
            points=rng.normal(size=(points * parts_per_object, 3)).astype(np.float32) * 0.2,
            colors=rng.integers(0, 256, size=(points * parts_per_object, 3), dtype=np.uint8),
        )
        objects.append(
            ObjectRec(okey, f"machine {i}", "espresso_machine", i % 5, cloud, {"brand": "acme"})
        )
        manual = f"{okey}/m1"
        for j in range(parts_per_object):
            pkey = f"{okey}/p{j}"
            pcloud = f"clouds/{okey}_p{j}.ply"
            clouds[pcloud] = Cloud(
                points=rng.normal(size=(points, 3)).astype(np.float32) * 0.02,
                colors=rng.integers(0, 256, size=(points, 3), dtype=np.uint8),
            )
            mesh = None
            if i == 0 and j == 0:
                mesh = f"meshes/{okey}_p{j}.glb"
                meshes[mesh] = b"glTF\x02\x00\x00\x00" + bytes(range(64))
            art = (
                Articulation("revolute", (0.0, 0.0, 1.0), (0.1, 0.0, 0.3), (-1.5, 1.5))
                if j % 2 == 0
                else None
            )
            parts.append(
                PartRec(
                    pkey,
                    okey,
                    f"part {j}",
                    labels[(i + j) % len(labels)],
                    pcloud,
                    (0.1 * j, 0.05, 0.3 + 0.01 * i),
                    _quat_about_z(0.3 * (i + j)),
                    art,
                    mesh,
                    {"size_cm": 3 + j},
                )
            )
            ikey = f"{manual}/s{j + 1}"
            instructions.append(
                InstructionRec(
                    ikey, okey, manual, "Make an espresso", j + 1, f"Turn part {j}", pkey
                )
            )
            for k in range(demos_per_instruction):
                m = 3 + k
                wp = np.zeros((m, 8))
                wp[:, 0] = [0] + [1] * (m - 2) + [0]
                wp[:, 1:4] = rng.normal(size=(m, 3)) * 0.05
                wp[:, 7] = 1.0
                demos.append(
                    DemonstrationRec(
                        f"d{len(demos):05d}",
                        ikey,
                        "expert" if k == 0 else "crowd",
                        None if k == 0 else workers[(i + j + k) % len(workers)],
                        "accepted" if k == 0 else "pending",
                        f"2026-12-{1 + k:02d}T02:00:0{k}Z",
                        wp,
                        {} if k == 0 else {"noise": None if k % 2 else "wrong_direction"},
                    )
                )
    return Dataset(
        "tiny", objects, parts, instructions, demos, clouds, meshes, generator="tests/conftest.py"
    )


@pytest.fixture
def make_dataset() -> Callable[..., Any]:
    """``make_dataset(n_objects=2, parts_per_object=2, demos_per_instruction=2, points=50)``."""
    return build_dataset


@pytest.fixture
def seed_db(db: TestDatabase) -> Callable[..., Any]:
    """``seed_db(ds=None) -> Dataset``: import ``ds`` (default: ``build_dataset()``) into db."""
    from app.core.blobs import BlobStore
    from app.services.dataset_io import import_all_or_nothing

    def seed(ds: Any = None) -> Any:
        ds = ds if ds is not None else build_dataset()
        import_all_or_nothing(db.sessionmaker, ds, BlobStore(db.settings().blobs_dir))
        return ds

    return seed
