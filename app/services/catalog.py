"""Read-side queries over objects, parts, manuals and instructions, and their API shapes.

Shared by the catalogue routes (app/api/objects.py) and the crowd routes, so a part or an
instruction looks the same wherever the API shows it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from sqlalchemy import func, select
from sqlalchemy.orm import Session, selectinload

from app.models import Demonstration, Instruction, Manual, Object, Part
from app.schemas import (
    Articulation,
    Frame,
    InstructionDetail,
    InstructionRead,
    ManualRead,
    ManualRef,
    ObjectDetail,
    ObjectPage,
    ObjectRef,
    ObjectSummary,
    PartRead,
)

API = "/api/v1"


def object_cloud_url(object_id: int) -> str:
    return f"{API}/objects/{object_id}/cloud"


def part_cloud_url(part_id: int) -> str:
    return f"{API}/parts/{part_id}/cloud"


def part_mesh_url(part_id: int) -> str:
    return f"{API}/parts/{part_id}/mesh"


def part_read(part: Part) -> PartRead:
    art: dict[str, Any] | None = part.articulation
    return PartRead(
        id=part.id,
        key=part.key,
        object_id=part.object_id,
        name=part.name,
        label=part.label,
        point_count=part.point_count,
        cloud_url=part_cloud_url(part.id),
        frame=Frame(origin=list(part.frame_origin), q=list(part.frame_q)),
        articulation=Articulation.model_validate(art) if art is not None else None,
        mesh_url=part_mesh_url(part.id) if part.mesh_blob else None,
        meta=dict(part.meta),
    )


def instruction_read(instruction: Instruction) -> InstructionRead:
    return InstructionRead(
        id=instruction.id,
        key=instruction.key,
        manual_id=instruction.manual_id,
        step=instruction.step,
        text=instruction.text,
        part_id=instruction.part_id,
    )


def manual_read(manual: Manual) -> ManualRead:
    return ManualRead(
        id=manual.id,
        key=manual.key,
        title=manual.title,
        instructions=[instruction_read(i) for i in manual.instructions],
    )


def _counts(session: Session, object_ids: Sequence[int]) -> tuple[dict[int, int], dict[int, int]]:
    if not object_ids:
        return {}, {}
    parts = session.execute(
        select(Part.object_id, func.count(Part.id))
        .where(Part.object_id.in_(object_ids))
        .group_by(Part.object_id)
    ).all()
    steps = session.execute(
        select(Manual.object_id, func.count(Instruction.id))
        .join(Instruction, Instruction.manual_id == Manual.id)
        .where(Manual.object_id.in_(object_ids))
        .group_by(Manual.object_id)
    ).all()
    return {o: n for o, n in parts}, {o: n for o, n in steps}


def _summary(obj: Object, n_parts: int, n_steps: int) -> dict[str, Any]:
    return {
        "id": obj.id,
        "key": obj.key,
        "name": obj.name,
        "category": obj.category,
        "fold": obj.fold,
        "point_count": obj.point_count,
        "part_count": n_parts,
        "instruction_count": n_steps,
        "cloud_url": object_cloud_url(obj.id),
    }


def list_objects(
    session: Session,
    *,
    limit: int,
    offset: int,
    category: str | None = None,
    fold: int | None = None,
) -> ObjectPage:
    """One page of objects ordered by id, optionally filtered by category and fold."""
    query = select(Object)
    if category is not None:
        query = query.where(Object.category == category)
    if fold is not None:
        query = query.where(Object.fold == fold)
    total = session.scalar(select(func.count()).select_from(query.subquery())) or 0
    objects = session.scalars(query.order_by(Object.id).limit(limit).offset(offset)).all()
    n_parts, n_steps = _counts(session, [o.id for o in objects])
    items = [
        ObjectSummary(**_summary(o, n_parts.get(o.id, 0), n_steps.get(o.id, 0))) for o in objects
    ]
    return ObjectPage(items=items, total=total, limit=limit, offset=offset)


def object_detail(session: Session, object_id: int) -> ObjectDetail | None:
    """An object with its parts and manuals (instructions in step order); None if unknown."""
    obj = session.scalar(
        select(Object)
        .where(Object.id == object_id)
        .options(
            selectinload(Object.parts),
            selectinload(Object.manuals).selectinload(Manual.instructions),
        )
    )
    if obj is None:
        return None
    n_steps = sum(len(m.instructions) for m in obj.manuals)
    return ObjectDetail(
        **_summary(obj, len(obj.parts), n_steps),
        meta=dict(obj.meta),
        parts=[part_read(p) for p in obj.parts],
        manuals=[manual_read(m) for m in obj.manuals],
    )


def instruction_detail(session: Session, instruction_id: int) -> InstructionDetail | None:
    """An instruction with its object, manual and part; None if unknown."""
    ins = session.scalar(
        select(Instruction)
        .where(Instruction.id == instruction_id)
        .options(selectinload(Instruction.manual).selectinload(Manual.object))
        .options(selectinload(Instruction.part))
    )
    if ins is None:
        return None
    n_demos = session.scalar(
        select(func.count(Demonstration.id)).where(Demonstration.instruction_id == ins.id)
    )
    obj = ins.manual.object
    return InstructionDetail(
        **instruction_read(ins).model_dump(),
        object=ObjectRef(id=obj.id, key=obj.key, name=obj.name),
        manual=ManualRef(id=ins.manual.id, key=ins.manual.key, title=ins.manual.title),
        part=part_read(ins.part),
        demonstration_count=n_demos or 0,
    )
