"""SQL tables of the platform (SQLAlchemy 2 typed ORM). Created by Alembic, never create_all().

Dataset records (docs/dataset-format.md) map one-to-one onto rows; each carries its dataset id in
a unique string ``key`` so that import and export round-trip, while foreign keys use integer ids.

* objects -> parts (clouds, part frame, articulation) and manuals -> instructions (ordered steps,
  each acting on one part of the same object);
* demonstrations: a trajectory for one instruction, waypoints in the contract layout of DESIGN.md
  (a JSON list of ``[g, tx, ty, tz, qx, qy, qz, qw]`` rows, metres, part frame);
* workers, crowd_sessions (an ordered list of assignments, Mechanical-Turk style) and assignments
  (one object and its manual);
* blobs: the index of the content-addressed files under ``DATA_DIR/blobs`` (app/core/blobs.py).

Enumerations are short strings guarded by CHECK constraints (portable across SQLite and
PostgreSQL, readable in SQL). Times are timezone-aware UTC.
"""

from __future__ import annotations

import uuid
from datetime import UTC, datetime
from typing import Any

from sqlalchemy import (
    JSON,
    Boolean,
    CheckConstraint,
    DateTime,
    Float,
    ForeignKey,
    Index,
    Integer,
    MetaData,
    String,
    Text,
    TypeDecorator,
    UniqueConstraint,
)
from sqlalchemy.engine import Dialect
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column, relationship

SOURCES = ("crowd", "expert", "seed", "model")
STATUSES = ("pending", "accepted", "rejected", "flagged")
WORKER_PLATFORMS = ("dataset", "prolific", "mturk", "invite")
SESSION_STAGES = ("walkthrough", "tutorial", "assignments", "complete")
ASSIGNMENT_STATES = ("open", "submitted", "expired")
BLOB_KEY_LENGTH = 64  # sha256 hex digest

NAMING_CONVENTION = {
    "ix": "ix_%(table_name)s_%(column_0_N_name)s",
    "uq": "uq_%(table_name)s_%(column_0_N_name)s",
    "ck": "ck_%(table_name)s_%(constraint_name)s",
    "fk": "fk_%(table_name)s_%(column_0_name)s_%(referred_table_name)s",
    "pk": "pk_%(table_name)s",
}


def utcnow() -> datetime:
    """Current time, timezone-aware UTC."""
    return datetime.now(UTC)


def new_key(prefix: str) -> str:
    """A fresh unique dataset key for rows made by the service, e.g. ``crowd-3f2a...``."""
    return f"{prefix}-{uuid.uuid4().hex}"


def _one_of(column: str, values: tuple[str, ...]) -> str:
    quoted = ", ".join(f"'{v}'" for v in values)
    return f"{column} IN ({quoted})"


class UTCDateTime(TypeDecorator[datetime]):
    """Stores UTC, returns aware UTC datetimes on every backend (SQLite has no time zones)."""

    impl = DateTime(timezone=True)
    cache_ok = True

    def process_bind_param(self, value: datetime | None, dialect: Dialect) -> datetime | None:
        if value is None:
            return None
        if value.tzinfo is None:
            raise ValueError("naive datetime given to a UTC column; use an aware datetime")
        value = value.astimezone(UTC)
        return value.replace(tzinfo=None) if dialect.name == "sqlite" else value

    def process_result_value(self, value: datetime | None, dialect: Dialect) -> datetime | None:
        if value is None:
            return None
        return value.replace(tzinfo=UTC) if value.tzinfo is None else value.astimezone(UTC)


class Base(DeclarativeBase):
    metadata = MetaData(naming_convention=NAMING_CONVENTION)
    type_annotation_map = {dict[str, Any]: JSON, list[Any]: JSON, datetime: UTCDateTime}


class Blob(Base):
    """One content-addressed file under ``DATA_DIR/blobs`` (sha256 of its bytes)."""

    __tablename__ = "blobs"

    sha256: Mapped[str] = mapped_column(String(BLOB_KEY_LENGTH), primary_key=True)
    size: Mapped[int] = mapped_column(Integer)
    media_type: Mapped[str] = mapped_column(String(100))
    created_at: Mapped[datetime] = mapped_column(default=utcnow)

    __table_args__ = (CheckConstraint("size >= 0", name="size"),)


class Object(Base):
    """An appliance (espresso machine, toaster...): a scene cloud split into parts."""

    __tablename__ = "objects"

    id: Mapped[int] = mapped_column(primary_key=True)
    key: Mapped[str] = mapped_column(String(200), unique=True)
    name: Mapped[str] = mapped_column(String(200))
    category: Mapped[str] = mapped_column(String(100), index=True)
    fold: Mapped[int] = mapped_column(Integer, index=True)
    #: Scene cloud (world frame) in the WebGL wire layout (docs/point-cloud-wire.md).
    cloud_blob: Mapped[str] = mapped_column(ForeignKey("blobs.sha256"))
    point_count: Mapped[int] = mapped_column(Integer)
    #: Relative path of the cloud in the dataset it was imported from (export reuses it).
    cloud_path: Mapped[str | None] = mapped_column(String(500))
    meta: Mapped[dict[str, Any]] = mapped_column(default=dict)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)

    parts: Mapped[list[Part]] = relationship(
        back_populates="object", order_by="Part.id", cascade="all, delete-orphan"
    )
    manuals: Mapped[list[Manual]] = relationship(
        back_populates="object", order_by="Manual.id", cascade="all, delete-orphan"
    )

    __table_args__ = (
        CheckConstraint("fold >= 0", name="fold"),
        CheckConstraint("point_count >= 0", name="point_count"),
    )


class Part(Base):
    """A segmented part of an object (knob, lever, nozzle...) with its part frame.

    The frame maps part to world coordinates: ``p_world = R(frame_q) p_part + frame_origin``
    (metres, quaternion x-y-z-w). ``articulation`` is ``{"type": "revolute"|"prismatic"|"fixed",
    "axis": [x,y,z], "origin": [x,y,z], "limits": [lo, hi]}`` in world coordinates or NULL.
    """

    __tablename__ = "parts"

    id: Mapped[int] = mapped_column(primary_key=True)
    key: Mapped[str] = mapped_column(String(200), unique=True)
    object_id: Mapped[int] = mapped_column(ForeignKey("objects.id", ondelete="CASCADE"), index=True)
    name: Mapped[str] = mapped_column(String(200))
    label: Mapped[str | None] = mapped_column(String(50), index=True)
    cloud_blob: Mapped[str] = mapped_column(ForeignKey("blobs.sha256"))
    point_count: Mapped[int] = mapped_column(Integer)
    cloud_path: Mapped[str | None] = mapped_column(String(500))
    frame_origin: Mapped[list[Any]] = mapped_column()
    frame_q: Mapped[list[Any]] = mapped_column()
    articulation: Mapped[dict[str, Any] | None] = mapped_column()
    #: Optional glTF binary mesh (y-up as glTF requires).
    mesh_blob: Mapped[str | None] = mapped_column(ForeignKey("blobs.sha256"))
    mesh_path: Mapped[str | None] = mapped_column(String(500))
    meta: Mapped[dict[str, Any]] = mapped_column(default=dict)

    object: Mapped[Object] = relationship(back_populates="parts")

    __table_args__ = (CheckConstraint("point_count >= 0", name="point_count"),)


class Manual(Base):
    """An object's manual: a titled, ordered list of instructions."""

    __tablename__ = "manuals"

    id: Mapped[int] = mapped_column(primary_key=True)
    key: Mapped[str] = mapped_column(String(200), unique=True)
    object_id: Mapped[int] = mapped_column(ForeignKey("objects.id", ondelete="CASCADE"), index=True)
    title: Mapped[str] = mapped_column(String(300))

    object: Mapped[Object] = relationship(back_populates="manuals")
    instructions: Mapped[list[Instruction]] = relationship(
        back_populates="manual", order_by="Instruction.step", cascade="all, delete-orphan"
    )


class Instruction(Base):
    """One manual step: natural-language text and the part it acts on (same object)."""

    __tablename__ = "instructions"

    id: Mapped[int] = mapped_column(primary_key=True)
    key: Mapped[str] = mapped_column(String(200), unique=True)
    manual_id: Mapped[int] = mapped_column(ForeignKey("manuals.id", ondelete="CASCADE"))
    step: Mapped[int] = mapped_column(Integer)
    text: Mapped[str] = mapped_column(Text)
    part_id: Mapped[int] = mapped_column(ForeignKey("parts.id", ondelete="CASCADE"), index=True)

    manual: Mapped[Manual] = relationship(back_populates="instructions")
    part: Mapped[Part] = relationship()

    __table_args__ = (
        UniqueConstraint("manual_id", "step"),
        CheckConstraint("step >= 1", name="step"),
    )


class Worker(Base):
    """A crowd worker, identified by marketplace + external id (``dataset`` for imported ones)."""

    __tablename__ = "workers"

    id: Mapped[int] = mapped_column(primary_key=True)
    platform: Mapped[str] = mapped_column(String(20))
    external_id: Mapped[str] = mapped_column(String(200))
    blocked: Mapped[bool] = mapped_column(Boolean, default=False)
    #: Agreement score in [0, 1] from crowd-quality checks; NULL until estimated.
    reliability: Mapped[float | None] = mapped_column(Float)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)

    __table_args__ = (
        UniqueConstraint("platform", "external_id"),
        CheckConstraint(_one_of("platform", WORKER_PLATFORMS), name="platform"),
        CheckConstraint(
            "reliability IS NULL OR (reliability >= 0 AND reliability <= 1)", name="reliability"
        ),
    )


class CrowdSession(Base):
    """A worker's visit: walkthrough, tutorial, then an ordered list of assignments.

    ``token_hash`` is the sha256 of the bearer token sent as ``X-Session-Token``
    (app/core/security.py); the token itself is never stored. ``external_session`` /
    ``external_study`` hold the marketplace's ids (Prolific SESSION_ID / STUDY_ID, MTurk
    assignmentId / hitId) and ``return_url`` MTurk's turkSubmitTo.
    """

    __tablename__ = "crowd_sessions"

    id: Mapped[int] = mapped_column(primary_key=True)
    token_hash: Mapped[str] = mapped_column(String(64), unique=True)
    worker_id: Mapped[int | None] = mapped_column(
        ForeignKey("workers.id", ondelete="SET NULL"), index=True
    )
    platform: Mapped[str] = mapped_column(String(20))
    external_session: Mapped[str | None] = mapped_column(String(200))
    external_study: Mapped[str | None] = mapped_column(String(200))
    return_url: Mapped[str | None] = mapped_column(String(2000))
    preview: Mapped[bool] = mapped_column(Boolean, default=False)
    stage: Mapped[str] = mapped_column(String(20), default="walkthrough")
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    completed_at: Mapped[datetime | None] = mapped_column()
    meta: Mapped[dict[str, Any]] = mapped_column(default=dict)

    worker: Mapped[Worker | None] = relationship()
    assignments: Mapped[list[Assignment]] = relationship(
        back_populates="session", order_by="Assignment.index", cascade="all, delete-orphan"
    )

    __table_args__ = (
        CheckConstraint(_one_of("platform", WORKER_PLATFORMS), name="platform"),
        CheckConstraint(_one_of("stage", SESSION_STAGES), name="stage"),
    )


class Assignment(Base):
    """One object and its manual, shown to a session at position ``index`` (0-based)."""

    __tablename__ = "assignments"

    id: Mapped[int] = mapped_column(primary_key=True)
    session_id: Mapped[int] = mapped_column(ForeignKey("crowd_sessions.id", ondelete="CASCADE"))
    index: Mapped[int] = mapped_column(Integer)
    object_id: Mapped[int] = mapped_column(ForeignKey("objects.id", ondelete="CASCADE"), index=True)
    manual_id: Mapped[int] = mapped_column(ForeignKey("manuals.id", ondelete="CASCADE"), index=True)
    state: Mapped[str] = mapped_column(String(20), default="open")
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    submitted_at: Mapped[datetime | None] = mapped_column()

    session: Mapped[CrowdSession] = relationship(back_populates="assignments")
    object: Mapped[Object] = relationship()
    manual: Mapped[Manual] = relationship()

    __table_args__ = (
        UniqueConstraint("session_id", "index"),
        CheckConstraint(_one_of("state", ASSIGNMENT_STATES), name="state"),
        CheckConstraint('"index" >= 0', name="index"),
    )


class Demonstration(Base):
    """A manipulation trajectory for one instruction.

    ``waypoints`` is the contract array as JSON: a list of ``[g, tx, ty, tz, qx, qy, qz, qw]``
    rows (g 0 open, 1 closed, 2 holding; metres; quaternion x-y-z-w; part frame).
    ``submission_key`` is the client's idempotency key (a UUID): unique, so a retried submit
    finds the first row instead of making a second one.
    """

    __tablename__ = "demonstrations"

    id: Mapped[int] = mapped_column(primary_key=True)
    key: Mapped[str] = mapped_column(String(200), unique=True, default=lambda: new_key("demo"))
    instruction_id: Mapped[int] = mapped_column(
        ForeignKey("instructions.id", ondelete="CASCADE"), index=True
    )
    source: Mapped[str] = mapped_column(String(20))
    worker_id: Mapped[int | None] = mapped_column(
        ForeignKey("workers.id", ondelete="SET NULL"), index=True
    )
    assignment_id: Mapped[int | None] = mapped_column(
        ForeignKey("assignments.id", ondelete="SET NULL"), index=True
    )
    submission_key: Mapped[str | None] = mapped_column(String(64), unique=True)
    waypoints: Mapped[list[Any]] = mapped_column()
    status: Mapped[str] = mapped_column(String(20), default="pending")
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    meta: Mapped[dict[str, Any]] = mapped_column(default=dict)

    instruction: Mapped[Instruction] = relationship()
    worker: Mapped[Worker | None] = relationship()
    assignment: Mapped[Assignment | None] = relationship()

    __table_args__ = (
        CheckConstraint(_one_of("source", SOURCES), name="source"),
        CheckConstraint(_one_of("status", STATUSES), name="status"),
        Index(None, "instruction_id", "source", "status"),
    )
