"""Dataset <-> database: lossless round trip, all-or-nothing import, conflicts, frames."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from sqlalchemy import select
from sqlalchemy.exc import IntegrityError

from app.core.blobs import BlobStore
from app.models import Demonstration, Instruction, Manual, Object, Part, Worker
from app.services.dataset_io import (
    export_dataset,
    format_created,
    import_all_or_nothing,
    parse_created,
    worker_identity,
)
from ml import trajectory
from ml.dataset import DatasetError, read_dataset, write_dataset
from tests.conftest import TestDatabase, build_dataset

#: Columns that record *when* a row was made, not what it holds.
VOLATILE = {"created_at"}
COMPARED = {
    "objects": Object,
    "parts": Part,
    "manuals": Manual,
    "instructions": Instruction,
    "demonstrations": Demonstration,
    "workers": Worker,
}


def _rows(db: TestDatabase) -> dict[str, list[dict[str, Any]]]:
    out: dict[str, list[dict[str, Any]]] = {}
    with db.session() as s:
        for name, model in COMPARED.items():
            columns = [c for c in model.__table__.columns if c.name not in VOLATILE]
            if name == "demonstrations":
                columns.append(model.__table__.c.created_at)  # comes from the dataset
            rows = s.execute(select(*columns).order_by(model.__table__.c.id)).mappings()
            out[name] = [dict(r) for r in rows]
    return out


def _files(root: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()
    }


def _blob_files(store: BlobStore) -> set[str]:
    return set(store.keys())


def test_round_trip_same_rows_same_bytes(db: TestDatabase, tmp_path: Path) -> None:
    store = BlobStore(tmp_path / "blobs")
    original = tmp_path / "original"
    write_dataset(build_dataset(n_objects=3), original)

    import_all_or_nothing(db.sessionmaker, read_dataset(original), store)
    rows_first = _rows(db)
    with db.session() as s:
        write_dataset(
            export_dataset(s, store, name="tiny", generator="tests/conftest.py"),
            tmp_path / "export1",
        )

    db.reset()
    assert db.count(Object) == 0
    import_all_or_nothing(db.sessionmaker, read_dataset(tmp_path / "export1"), store)
    assert _rows(db) == rows_first
    with db.session() as s:
        write_dataset(
            export_dataset(s, store, name="tiny", generator="tests/conftest.py"),
            tmp_path / "export2",
        )

    first, second = _files(tmp_path / "export1"), _files(tmp_path / "export2")
    assert first == second
    assert first == _files(original)  # paths kept, floats exact: the original bytes come back
    assert len(rows_first["demonstrations"]) == 3 * 2 * 2


def test_rows_hold_the_dataset(db: TestDatabase, tmp_path: Path) -> None:
    ds = build_dataset()
    import_all_or_nothing(db.sessionmaker, ds, BlobStore(tmp_path / "blobs"))
    with db.session() as s:
        demo = s.scalars(select(Demonstration).where(Demonstration.key == "d00001")).one()
        assert demo.instruction.key == "obj000/m1/s1"
        assert demo.source == "crowd" and demo.status == "pending"
        np.testing.assert_array_equal(np.array(demo.waypoints), ds.demonstrations[1].waypoints)
        assert demo.meta == {"noise": None}
        assert format_created(demo.created_at) == "2026-12-02T02:00:01Z"
        workers = {(w.platform, w.external_id) for w in s.scalars(select(Worker))}
        assert workers == {("dataset", "w-alice"), ("prolific", "5f3c")}
        part = s.scalars(select(Part).where(Part.key == "obj000/p0")).one()
        assert part.articulation == {
            "type": "revolute",
            "axis": [0.0, 0.0, 1.0],
            "origin": [0.1, 0.0, 0.3],
            "limits": [-1.5, 1.5],
        }
        assert part.point_count == 50 and part.mesh_blob is not None


def test_failure_inside_the_transaction_leaves_nothing(db: TestDatabase, tmp_path: Path) -> None:
    store = BlobStore(tmp_path / "blobs")
    import_all_or_nothing(db.sessionmaker, build_dataset(n_objects=1), store)
    before_rows, before_blobs = db.table_rows(), _blob_files(store)

    bad = build_dataset(n_objects=3)  # shares obj000's clouds (same seed), adds new ones
    for rec in bad.objects + bad.parts:
        rec.id = "x-" + rec.id
    for p in bad.parts:
        p.object = "x-" + p.object
    bad.instructions = [
        dataclasses.replace(
            i, id="x-" + i.id, object="x-" + i.object, manual="x-" + i.manual, part="x-" + i.part
        )
        for i in bad.instructions
    ]
    for d in bad.demonstrations:
        d.id, d.instruction = "x-" + d.id, "x-" + d.instruction
    bad.demonstrations[-1].status = "lost"  # only the database's CHECK constraint catches this

    with pytest.raises(IntegrityError):
        import_all_or_nothing(db.sessionmaker, bad, store)
    assert db.table_rows() == before_rows
    assert _blob_files(store) == before_blobs  # new blobs removed, shared ones kept


def test_ids_already_in_the_database_are_refused(db: TestDatabase, tmp_path: Path) -> None:
    store = BlobStore(tmp_path / "blobs")
    import_all_or_nothing(db.sessionmaker, build_dataset(n_objects=1), store)
    before = db.table_rows()
    with pytest.raises(DatasetError) as info:
        import_all_or_nothing(db.sessionmaker, build_dataset(n_objects=2), store)
    assert (info.value.path, info.value.line) == ("objects.jsonl", 1)
    assert "already in the database" in info.value.message
    assert db.table_rows() == before


def test_too_long_strings_are_named(db: TestDatabase, tmp_path: Path) -> None:
    ds = build_dataset(n_objects=1)
    ds.parts[1].label = "l" * 51
    with pytest.raises(DatasetError) as info:
        import_all_or_nothing(db.sessionmaker, ds, BlobStore(tmp_path / "blobs"))
    assert (info.value.path, info.value.line) == ("parts.jsonl", 2)
    assert db.count(Object) == 0


def test_world_frame_demonstrations_are_stored_in_the_part_frame(
    db: TestDatabase, tmp_path: Path
) -> None:
    ds = build_dataset(n_objects=1)
    root = tmp_path / "world"
    write_dataset(ds, root)
    part = next(p for p in ds.parts if p.id == "obj000/p1")
    lines = (root / "demonstrations.jsonl").read_text().splitlines()
    demo = json.loads(lines[2])  # first demonstration of obj000/m1/s2 (part obj000/p1)
    assert demo["instruction"] == "obj000/m1/s2"
    part_frame = ds.demonstrations[2].waypoints
    world = trajectory.to_world(part_frame, part.origin, part.q)
    demo["frame"], demo["waypoints"] = "world", trajectory.to_named(world)
    lines[2] = json.dumps(demo, sort_keys=True)
    (root / "demonstrations.jsonl").write_text("\n".join(lines) + "\n")

    import_all_or_nothing(db.sessionmaker, read_dataset(root), BlobStore(tmp_path / "blobs"))
    with db.session() as s:
        stored = s.scalars(select(Demonstration).where(Demonstration.key == demo["id"])).one()
    np.testing.assert_allclose(np.array(stored.waypoints), part_frame, atol=1e-12)
    assert not np.allclose(world[:, 1:4], part_frame[:, 1:4])


def test_time_and_worker_helpers() -> None:
    assert format_created(parse_created("2026-12-14T02:00:00Z", "f", 1)) == "2026-12-14T02:00:00Z"
    assert format_created(parse_created("2026-12-14T04:00:00.25+02:00", "f", 1)) == (
        "2026-12-14T02:00:00.250000Z"
    )
    assert format_created(parse_created("2026-12-14T02:00:00", "f", 1)) == "2026-12-14T02:00:00Z"
    with pytest.raises(DatasetError, match="f:3: created"):
        parse_created("yesterday", "f", 3)
    assert worker_identity("mturk:A1B2") == ("mturk", "A1B2")
    assert worker_identity("alice") == ("dataset", "alice")
    assert worker_identity("lab:alice") == ("dataset", "lab:alice")
