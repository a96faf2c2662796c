"""API response models (pydantic), separate from the tables in app/models.py.

Ids on the wire are the integer primary keys; ``key`` is the dataset id (docs/dataset-format.md).
Frames: ``p_world = R(q) p_part + origin``, metres, quaternion x-y-z-w. URLs are absolute paths.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field


class Schema(BaseModel):
    model_config = ConfigDict(from_attributes=True)


class Frame(Schema):
    origin: list[float] = Field(description="Part-frame origin in world coordinates (m).")
    q: list[float] = Field(description="Part-frame rotation, quaternion x-y-z-w.")


class Articulation(Schema):
    type: Literal["revolute", "prismatic", "fixed"]
    axis: list[float]
    origin: list[float]
    limits: list[float] = Field(description="[lo, hi]: radians (revolute) or metres (prismatic).")


class PartRead(Schema):
    id: int
    key: str
    object_id: int
    name: str
    label: str | None = Field(description="Expert label: knob, lever, nozzle, ... or null.")
    point_count: int
    cloud_url: str
    frame: Frame
    articulation: Articulation | None
    mesh_url: str | None
    meta: dict[str, Any]


class InstructionRead(Schema):
    id: int
    key: str
    manual_id: int
    step: int = Field(description="1-based position in the manual.")
    text: str
    part_id: int


class ManualRead(Schema):
    id: int
    key: str
    title: str
    instructions: list[InstructionRead]


class ObjectSummary(Schema):
    id: int
    key: str
    name: str
    category: str
    fold: int = Field(description="Cross-validation fold (the split is by object).")
    point_count: int
    part_count: int
    instruction_count: int
    cloud_url: str


class ObjectPage(Schema):
    items: list[ObjectSummary]
    total: int
    limit: int
    offset: int


class ObjectDetail(ObjectSummary):
    meta: dict[str, Any]
    parts: list[PartRead]
    manuals: list[ManualRead]


class ObjectRef(Schema):
    id: int
    key: str
    name: str


class ManualRef(Schema):
    id: int
    key: str
    title: str


class InstructionDetail(InstructionRead):
    object: ObjectRef
    manual: ManualRef
    part: PartRead
    demonstration_count: int = Field(description="Stored demonstrations of this instruction.")


class Health(Schema):
    status: Literal["ok"]
    database: str = Field(description="Backend name, e.g. sqlite or postgresql.")
    revision: str | None = Field(description="Alembic revision of the database.")
