"""Catalogue routes: objects with their parts, manuals and instructions (read-only)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Path, Query

from app.api.errors import not_found
from app.core.db import SessionDep
from app.schemas import InstructionDetail, ObjectDetail, ObjectPage
from app.services import catalog

router = APIRouter(prefix="/api/v1", tags=["catalogue"])

#: Integer primary keys (PostgreSQL INTEGER); anything else names no resource (404).
MAX_ID = 2**31 - 1
IdPath = Annotated[int, Path(ge=1, le=MAX_ID, description="Integer id.")]


@router.get("/objects", response_model=ObjectPage, summary="List objects")
def list_objects(
    session: SessionDep,
    limit: Annotated[int, Query(ge=1, le=1000, description="Page size.")] = 100,
    offset: Annotated[int, Query(ge=0, le=MAX_ID, description="Objects to skip.")] = 0,
    category: Annotated[str | None, Query(max_length=100, description="Only this one.")] = None,
    fold: Annotated[int | None, Query(ge=0, le=1000, description="Only this fold.")] = None,
) -> ObjectPage:
    """Objects ordered by id, with counts of parts and instructions."""
    return catalog.list_objects(session, limit=limit, offset=offset, category=category, fold=fold)


@router.get("/objects/{object_id}", response_model=ObjectDetail, summary="One object")
def get_object(object_id: IdPath, session: SessionDep) -> ObjectDetail:
    """The object, its parts (frames, articulation, cloud URLs) and manuals with their steps."""
    detail = catalog.object_detail(session, object_id)
    if detail is None:
        raise not_found("object", object_id)
    return detail


@router.get(
    "/instructions/{instruction_id}", response_model=InstructionDetail, summary="One instruction"
)
def get_instruction(instruction_id: IdPath, session: SessionDep) -> InstructionDetail:
    """The instruction with its object, manual and the part it acts on."""
    detail = catalog.instruction_detail(session, instruction_id)
    if detail is None:
        raise not_found("instruction", instruction_id)
    return detail
