"""Dataset <-> database: map :class:`ml.dataset.Dataset` records to rows and back.

* :func:`import_dataset` adds one dataset's rows to an open session (no commit) and writes its
  clouds as blobs, already in the WebGL wire layout (app/core/cloud_wire.py), so the API serves
  them as plain file sends. Dataset ids become the rows' ``key`` columns.
* :func:`import_all_or_nothing` is the all-or-nothing import used by the CLI: one transaction;
  on any failure the transaction is rolled back and the blobs this import created are removed.
* :func:`export_dataset` reads the database back into a ``Dataset`` (for
  ``ml.dataset.write_dataset``); export after import after export reproduces the same rows and
  the same bytes.

Waypoints are stored as the contract array (DESIGN.md) in JSON: ``[[g, tx, ty, tz, qx, qy, qz,
qw], ...]`` in the part frame; the reader (ml/dataset.py) has already converted world-frame
demonstrations. Workers named ``"prolific:ABC"`` map to platform ``prolific``, external id
``ABC``; other names to platform ``dataset``.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Any

import numpy as np
from sqlalchemy import select
from sqlalchemy.orm import Session, selectinload, sessionmaker

from app.core import cloud_wire
from app.core.blobs import BlobBatch, BlobStore
from app.core.db import session_scope
from app.models import (
    WORKER_PLATFORMS,
    Blob,
    Demonstration,
    Instruction,
    Manual,
    Object,
    Part,
    Worker,
)
from ml.dataset import (
    DEMONSTRATIONS_FILE,
    INSTRUCTIONS_FILE,
    OBJECTS_FILE,
    PARTS_FILE,
    Articulation,
    Cloud,
    Dataset,
    DatasetError,
    DemonstrationRec,
    InstructionRec,
    ObjectRec,
    PartRec,
    check_references,
)

GLB_MEDIA_TYPE = "model/gltf-binary"
#: Column widths of app/models.py that dataset strings must fit.
_LIMITS = {"key": 200, "name": 200, "category": 100, "label": 50, "title": 300, "worker": 200}
_CHUNK = 500
_SAFE_KEY = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*(/[A-Za-z0-9][A-Za-z0-9_.-]*)*$")

#: ``progress(stage, done, total)``: called as the import advances (stage: "clouds", "rows").
Progress = Callable[[str, int, int], None]


@dataclass(frozen=True)
class ImportSummary:
    objects: int
    parts: int
    manuals: int
    instructions: int
    demonstrations: int
    workers: int
    blobs_created: int


# --------------------------------------------------------------------------------------------
# Import


def _check_width(value: str | None, what: str, path: str, line: int) -> None:
    limit = _LIMITS[what if what in _LIMITS else "key"]
    if value is not None and len(value) > limit:
        raise DatasetError(path, line, f"{what} is longer than {limit} characters: {value!r}")


def _existing(session: Session, column: Any, keys: Sequence[str]) -> set[str]:
    found: set[str] = set()
    for start in range(0, len(keys), _CHUNK):
        chunk = list(keys[start : start + _CHUNK])
        found.update(session.scalars(select(column).where(column.in_(chunk))))
    return found


def _refuse_existing(
    session: Session, column: Any, keys: Sequence[str], path: str, what: str
) -> None:
    taken = _existing(session, column, keys)
    if taken:
        line = next(n for n, k in enumerate(keys, start=1) if k in taken)
        raise DatasetError(
            path,
            line,
            f"{what} {keys[line - 1]!r} is already in the database "
            f"({len(taken)} {what}(s) of this dataset are); import into an empty database "
            "or give the records new ids",
        )


def _check_widths(ds: Dataset) -> None:
    for n, o in enumerate(ds.objects, start=1):
        _check_width(o.id, "key", OBJECTS_FILE, n)
        _check_width(o.name, "name", OBJECTS_FILE, n)
        _check_width(o.category, "category", OBJECTS_FILE, n)
    for n, p in enumerate(ds.parts, start=1):
        _check_width(p.id, "key", PARTS_FILE, n)
        _check_width(p.name, "name", PARTS_FILE, n)
        _check_width(p.label, "label", PARTS_FILE, n)
    for n, i in enumerate(ds.instructions, start=1):
        _check_width(i.id, "key", INSTRUCTIONS_FILE, n)
        _check_width(i.manual, "key", INSTRUCTIONS_FILE, n)
        _check_width(i.manual_title, "title", INSTRUCTIONS_FILE, n)
    for n, d in enumerate(ds.demonstrations, start=1):
        _check_width(d.id, "key", DEMONSTRATIONS_FILE, n)
        _check_width(d.worker, "worker", DEMONSTRATIONS_FILE, n)


def parse_created(text: str, path: str, line: int) -> datetime:
    """An ISO 8601 time as aware UTC (a time without offset is taken as UTC)."""
    try:
        value = datetime.fromisoformat(text.replace("Z", "+00:00"))
    except ValueError:
        raise DatasetError(path, line, f"created must be an ISO 8601 time, got {text!r}") from None
    return value.replace(tzinfo=UTC) if value.tzinfo is None else value.astimezone(UTC)


def format_created(value: datetime) -> str:
    """``2026-12-14T02:00:00Z`` (microseconds only when present)."""
    value = value.astimezone(UTC)
    text = value.strftime("%Y-%m-%dT%H:%M:%S")
    if value.microsecond:
        text += f".{value.microsecond:06d}"
    return text + "Z"


def worker_identity(name: str) -> tuple[str, str]:
    """``"prolific:ABC"`` -> ``("prolific", "ABC")``; other names -> ``("dataset", name)``."""
    platform, sep, external = name.partition(":")
    if sep and external and platform in WORKER_PLATFORMS and platform != "dataset":
        return platform, external
    return "dataset", name


def worker_name(worker: Worker) -> str:
    """The dataset name of a worker (inverse of :func:`worker_identity`)."""
    if worker.platform == "dataset":
        return worker.external_id
    return f"{worker.platform}:{worker.external_id}"


def _waypoint_rows(waypoints: np.ndarray) -> list[list[float]]:
    arr = np.asarray(waypoints, dtype=np.float64)
    return [[float(v) for v in row] for row in arr]


def _articulation_json(art: Articulation | None) -> dict[str, Any] | None:
    if art is None:
        return None
    return {
        "type": art.type,
        "axis": [float(v) for v in art.axis],
        "origin": [float(v) for v in art.origin],
        "limits": [float(v) for v in art.limits],
    }


def _workers(session: Session, names: Iterable[str]) -> tuple[dict[str, Worker], int]:
    wanted = sorted(set(names))
    by_name: dict[str, Worker] = {}
    created = 0
    for name in wanted:
        platform, external = worker_identity(name)
        worker = session.scalar(
            select(Worker).where(Worker.platform == platform, Worker.external_id == external)
        )
        if worker is None:
            worker = Worker(platform=platform, external_id=external)
            session.add(worker)
            created += 1
        by_name[name] = worker
    return by_name, created


def import_dataset(
    session: Session, ds: Dataset, blobs: BlobBatch, *, progress: Progress | None = None
) -> ImportSummary:
    """Add the rows of ``ds`` to ``session`` and its clouds/meshes to ``blobs``; no commit.

    Raises :class:`ml.dataset.DatasetError` (file, line, message) for a dataset that does not
    fit the database: broken references, ids already present, strings wider than the columns.
    The caller owns the transaction (see :func:`import_all_or_nothing`).
    """
    report = progress or (lambda stage, done, total: None)
    check_references(ds)
    _check_widths(ds)
    _refuse_existing(session, Object.key, [o.id for o in ds.objects], OBJECTS_FILE, "object")
    _refuse_existing(session, Part.key, [p.id for p in ds.parts], PARTS_FILE, "part")
    manual_keys = list(dict.fromkeys(i.manual for i in ds.instructions))
    _refuse_existing(session, Manual.key, manual_keys, INSTRUCTIONS_FILE, "manual")
    _refuse_existing(
        session, Instruction.key, [i.id for i in ds.instructions], INSTRUCTIONS_FILE, "instruction"
    )
    _refuse_existing(
        session,
        Demonstration.key,
        [d.id for d in ds.demonstrations],
        DEMONSTRATIONS_FILE,
        "demonstration",
    )

    # Blobs: every referenced cloud once, in the wire layout; meshes as they are.
    cloud_paths = list(dict.fromkeys([o.cloud for o in ds.objects] + [p.cloud for p in ds.parts]))
    mesh_paths = list(dict.fromkeys(p.mesh for p in ds.parts if p.mesh is not None))
    cloud_key: dict[str, tuple[str, int]] = {}
    pending_blobs: dict[str, Blob] = {}
    total = len(cloud_paths) + len(mesh_paths)
    for n, rel in enumerate(cloud_paths, start=1):
        cloud = ds.clouds[rel]
        try:
            data = cloud_wire.encode(cloud.points, cloud.colors)
        except ValueError as exc:
            raise DatasetError(rel, None, str(exc)) from None
        key = blobs.put(data)
        cloud_key[rel] = (key, len(cloud.points))
        pending_blobs.setdefault(
            key, Blob(sha256=key, size=len(data), media_type=cloud_wire.MEDIA_TYPE)
        )
        report("clouds", n, total)
    mesh_key: dict[str, str] = {}
    for n, rel in enumerate(mesh_paths, start=len(cloud_paths) + 1):
        data = ds.meshes[rel]
        key = blobs.put(data)
        mesh_key[rel] = key
        pending_blobs.setdefault(key, Blob(sha256=key, size=len(data), media_type=GLB_MEDIA_TYPE))
        report("clouds", n, total)
    known = _existing(session, Blob.sha256, list(pending_blobs))
    session.add_all(b for k, b in pending_blobs.items() if k not in known)

    objects: dict[str, Object] = {}
    for o in ds.objects:
        key, count = cloud_key[o.cloud]
        objects[o.id] = Object(
            key=o.id,
            name=o.name,
            category=o.category,
            fold=o.fold,
            cloud_blob=key,
            point_count=count,
            cloud_path=o.cloud,
            meta=dict(o.meta),
        )
    parts: dict[str, Part] = {}
    for p in ds.parts:
        key, count = cloud_key[p.cloud]
        parts[p.id] = Part(
            key=p.id,
            object=objects[p.object],
            name=p.name,
            label=p.label,
            cloud_blob=key,
            point_count=count,
            cloud_path=p.cloud,
            frame_origin=[float(v) for v in p.origin],
            frame_q=[float(v) for v in p.q],
            articulation=_articulation_json(p.articulation),
            mesh_blob=mesh_key[p.mesh] if p.mesh is not None else None,
            mesh_path=p.mesh,
            meta=dict(p.meta),
        )
    manuals: dict[str, Manual] = {}
    instructions: dict[str, Instruction] = {}
    for i in ds.instructions:
        manual = manuals.get(i.manual)
        if manual is None:
            manual = Manual(key=i.manual, object=objects[i.object], title=i.manual_title)
            manuals[i.manual] = manual
        instructions[i.id] = Instruction(
            key=i.id, manual=manual, step=i.step, text=i.text, part=parts[i.part]
        )
    session.add_all(objects.values())
    session.add_all(parts.values())
    session.add_all(manuals.values())
    session.add_all(instructions.values())
    session.flush()
    report("rows", 0, len(ds.demonstrations))

    workers, workers_created = _workers(
        session, (d.worker for d in ds.demonstrations if d.worker is not None)
    )
    for n, d in enumerate(ds.demonstrations, start=1):
        session.add(
            Demonstration(
                key=d.id,
                instruction=instructions[d.instruction],
                source=d.source,
                worker=workers[d.worker] if d.worker is not None else None,
                waypoints=_waypoint_rows(d.waypoints),
                status=d.status,
                created_at=parse_created(d.created, DEMONSTRATIONS_FILE, n),
                meta=dict(d.meta),
            )
        )
        if n % 1000 == 0:
            session.flush()
            report("rows", n, len(ds.demonstrations))
    session.flush()
    report("rows", len(ds.demonstrations), len(ds.demonstrations))
    return ImportSummary(
        objects=len(objects),
        parts=len(parts),
        manuals=len(manuals),
        instructions=len(instructions),
        demonstrations=len(ds.demonstrations),
        workers=workers_created,
        blobs_created=len(blobs.created),
    )


def import_all_or_nothing(
    factory: sessionmaker[Session],
    ds: Dataset,
    store: BlobStore,
    *,
    progress: Progress | None = None,
) -> ImportSummary:
    """Import ``ds`` in one transaction; on failure nothing stays: no rows, no new blobs.

    Blobs that existed before, or that another transaction committed meanwhile (still in the
    ``blobs`` table), are kept.
    """
    batch = store.batch()
    try:
        with session_scope(factory) as session:
            return import_dataset(session, ds, batch, progress=progress)
    except BaseException:
        if batch.created:
            with session_scope(factory) as session:
                keep = _existing(session, Blob.sha256, list(batch.created))
            batch.discard(keep=keep)
        raise


# --------------------------------------------------------------------------------------------
# Export


def _asset_path(
    kind: str, stored: str | None, key: str, blob: str, ext: str, used: dict[str, str]
) -> str:
    """The dataset path of an asset: the path it was imported from when that is still free
    (another row may hold the same path with other bytes), else ``<kind>/<key>.<ext>`` when
    the key is a plain path, else a name from the digest."""
    candidates = [stored] if stored else []
    if _SAFE_KEY.match(key):
        candidates.append(f"{kind}/{key}.{ext}")
    candidates.append(f"{kind}/{blob[:16]}.{ext}")
    for rel in candidates:
        if used.get(rel, blob) == blob:
            used[rel] = blob
            return rel
    rel = f"{kind}/{blob}.{ext}"
    used[rel] = blob
    return rel


def export_dataset(
    session: Session, blobs: BlobStore, *, name: str = "robobarista-export", generator: str = ""
) -> Dataset:
    """The whole database as a :class:`Dataset` (rows in id order), clouds from the blobs."""
    objects_q = (
        select(Object)
        .order_by(Object.id)
        .options(
            selectinload(Object.parts),
            selectinload(Object.manuals).selectinload(Manual.instructions),
        )
    )
    demos_q = (
        select(Demonstration)
        .order_by(Demonstration.id)
        .options(selectinload(Demonstration.instruction), selectinload(Demonstration.worker))
    )
    used: dict[str, str] = {}
    clouds: dict[str, Cloud] = {}
    meshes: dict[str, bytes] = {}

    def cloud_path(stored: str | None, key: str, blob: str) -> str:
        rel = _asset_path("clouds", stored, key, blob, "ply", used)
        if rel not in clouds:
            points, colors = cloud_wire.decode(blobs.read(blob))
            clouds[rel] = Cloud(points=points, colors=colors)
        return rel

    objects: list[ObjectRec] = []
    parts: list[PartRec] = []
    instructions: list[InstructionRec] = []
    part_keys: dict[int, str] = {}
    for obj in session.scalars(objects_q):
        objects.append(
            ObjectRec(
                id=obj.key,
                name=obj.name,
                category=obj.category,
                fold=obj.fold,
                cloud=cloud_path(obj.cloud_path, obj.key, obj.cloud_blob),
                meta=dict(obj.meta),
            )
        )
        for part in obj.parts:
            part_keys[part.id] = part.key
            mesh = None
            if part.mesh_blob is not None:
                mesh = _asset_path("meshes", part.mesh_path, part.key, part.mesh_blob, "glb", used)
                meshes.setdefault(mesh, blobs.read(part.mesh_blob))
            art = part.articulation
            parts.append(
                PartRec(
                    id=part.key,
                    object=obj.key,
                    name=part.name,
                    label=part.label,
                    cloud=cloud_path(part.cloud_path, part.key, part.cloud_blob),
                    origin=tuple(part.frame_origin),
                    q=tuple(part.frame_q),
                    articulation=None
                    if art is None
                    else Articulation(
                        type=art["type"],
                        axis=tuple(art["axis"]),
                        origin=tuple(art["origin"]),
                        limits=tuple(art["limits"]),
                    ),
                    mesh=mesh,
                    meta=dict(part.meta),
                )
            )
        steps = [(ins, manual) for manual in obj.manuals for ins in manual.instructions]
        for ins, manual in sorted(steps, key=lambda pair: pair[0].id):
            instructions.append(
                InstructionRec(
                    id=ins.key,
                    object=obj.key,
                    manual=manual.key,
                    manual_title=manual.title,
                    step=ins.step,
                    text=ins.text,
                    part=part_keys[ins.part_id],
                )
            )
    demonstrations = [
        DemonstrationRec(
            id=d.key,
            instruction=d.instruction.key,
            source=d.source,
            worker=worker_name(d.worker) if d.worker is not None else None,
            status=d.status,
            created=format_created(d.created_at),
            waypoints=np.asarray(d.waypoints, dtype=np.float64).reshape(-1, 8),
            meta=dict(d.meta),
        )
        for d in session.scalars(demos_q)
    ]
    return Dataset(
        name=name,
        objects=objects,
        parts=parts,
        instructions=instructions,
        demonstrations=demonstrations,
        clouds=clouds,
        meshes=meshes,
        generator=generator,
    )
