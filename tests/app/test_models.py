"""The schema made by the migrations: matches the models, enforces its constraints."""

from __future__ import annotations

import pkgutil
from datetime import UTC, datetime, timedelta, timezone
from importlib import import_module

import pytest
from alembic import command
from alembic.autogenerate import compare_metadata
from alembic.runtime.migration import MigrationContext
from sqlalchemy import inspect, text
from sqlalchemy.exc import IntegrityError, StatementError

import app
from app.core.migrate import alembic_config, current_revision, head_revision
from app.models import (
    Base,
    Blob,
    Demonstration,
    Instruction,
    Manual,
    Object,
    Part,
    Worker,
)
from tests.conftest import TestDatabase

for _m in pkgutil.iter_modules(app.__path__):
    if _m.name.endswith("models"):
        import_module(f"app.{_m.name}")

CORE_TABLES = {
    "blobs",
    "objects",
    "parts",
    "manuals",
    "instructions",
    "demonstrations",
    "workers",
    "crowd_sessions",
    "assignments",
}


def _catalogue(db: TestDatabase) -> Instruction:
    """One object with one part, manual and instruction, committed."""
    with db.session() as s:
        s.add(Blob(sha256="a" * 64, size=15, media_type="application/octet-stream"))
        obj = Object(
            key="o1",
            name="machine",
            category="espresso",
            fold=0,
            cloud_blob="a" * 64,
            point_count=1,
        )
        part = Part(
            key="o1/p1",
            object=obj,
            name="knob",
            label="knob",
            cloud_blob="a" * 64,
            point_count=1,
            frame_origin=[0, 0, 0],
            frame_q=[0, 0, 0, 1],
        )
        manual = Manual(key="o1/m1", object=obj, title="Make coffee")
        ins = Instruction(key="o1/m1/s1", manual=manual, step=1, text="Turn the knob", part=part)
        s.add_all([obj, part, manual, ins])
    return ins


def test_migrations_reach_head_and_match_the_models(db: TestDatabase) -> None:
    assert current_revision(db.engine) == head_revision()
    assert set(inspect(db.engine).get_table_names()) >= CORE_TABLES
    with db.engine.connect() as conn:
        diff = compare_metadata(
            MigrationContext.configure(conn, opts={"compare_type": True}), Base.metadata
        )
    assert diff == []


def test_downgrade_to_base_and_up_again(db: TestDatabase) -> None:
    cfg = alembic_config(db.url)
    command.downgrade(cfg, "base")
    assert not CORE_TABLES & set(inspect(db.engine).get_table_names())
    command.upgrade(cfg, "head")
    assert current_revision(db.engine) == head_revision()


def test_rows_and_relationships(db: TestDatabase) -> None:
    ins = _catalogue(db)
    with db.session() as s:
        s.add(
            Demonstration(
                instruction_id=ins.id,
                source="expert",
                status="accepted",
                waypoints=[[0, 0.1, 0.2, 0.3, 0, 0, 0, 1]],
                meta={"noise": None},
            )
        )
    with db.session() as s:
        demo = s.query(Demonstration).one()
        assert demo.key.startswith("demo-")
        assert demo.waypoints == [[0, 0.1, 0.2, 0.3, 0, 0, 0, 1]]
        assert demo.meta == {"noise": None}
        assert demo.instruction.part.key == "o1/p1"
        assert demo.created_at.tzinfo is not None
        obj = s.query(Object).one()
        assert [p.key for p in obj.parts] == ["o1/p1"]
        assert [i.key for m in obj.manuals for i in m.instructions] == ["o1/m1/s1"]


def test_times_round_trip_as_aware_utc(db: TestDatabase) -> None:
    ins = _catalogue(db)
    when = datetime(2026, 12, 14, 3, 4, 5, 123456, tzinfo=timezone(timedelta(hours=2)))
    with db.session() as s:
        s.add(Demonstration(instruction_id=ins.id, source="crowd", waypoints=[], created_at=when))
    with db.session() as s:
        got = s.query(Demonstration).one().created_at
    assert got == when and got.tzinfo == UTC and got.hour == 1
    with pytest.raises(StatementError, match="naive"), db.session() as s:
        s.add(
            Demonstration(
                instruction_id=ins.id, source="crowd", waypoints=[], created_at=datetime(2026, 1, 1)
            )
        )


def test_submission_key_is_unique(db: TestDatabase) -> None:
    ins = _catalogue(db)
    with db.session() as s:
        s.add(
            Demonstration(instruction_id=ins.id, source="crowd", waypoints=[], submission_key="k-1")
        )
    with pytest.raises(IntegrityError), db.session() as s:
        s.add(
            Demonstration(instruction_id=ins.id, source="crowd", waypoints=[], submission_key="k-1")
        )
    assert db.count(Demonstration) == 1


@pytest.mark.parametrize(("column", "value"), [("source", "robot"), ("status", "maybe")])
def test_enumerations_are_checked(db: TestDatabase, column: str, value: str) -> None:
    ins = _catalogue(db)
    values = {"instruction_id": ins.id, "source": "crowd", "status": "pending", "waypoints": []}
    values[column] = value
    with pytest.raises(IntegrityError), db.session() as s:
        s.add(Demonstration(**values))


def test_foreign_keys_are_enforced(db: TestDatabase) -> None:
    with pytest.raises(IntegrityError), db.session() as s:
        s.add(Demonstration(instruction_id=12345, source="crowd", waypoints=[]))
    with pytest.raises(IntegrityError), db.session() as s:
        s.add(Object(key="o", name="n", category="c", fold=0, cloud_blob="f" * 64, point_count=0))


def test_worker_identity_is_unique_and_reliability_bounded(db: TestDatabase) -> None:
    with db.session() as s:
        s.add(Worker(platform="prolific", external_id="abc"))
    with pytest.raises(IntegrityError), db.session() as s:
        s.add(Worker(platform="prolific", external_id="abc"))
    with pytest.raises(IntegrityError), db.session() as s:
        s.add(Worker(platform="prolific", external_id="other", reliability=1.5))
    with pytest.raises(IntegrityError), db.session() as s:
        s.add(Worker(platform="fiverr", external_id="x"))


def test_sqlite_runs_with_wal_and_foreign_keys(sqlite_db: TestDatabase) -> None:
    with sqlite_db.engine.connect() as conn:
        assert conn.execute(text("PRAGMA journal_mode")).scalar() == "wal"
        assert conn.execute(text("PRAGMA foreign_keys")).scalar() == 1
