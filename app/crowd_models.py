"""Crowd-only tables on top of :mod:`app.models`: editor drafts and invite links.

Created by the Alembic revision ``0002_crowd`` (never ``create_all``). They share
``app.models.Base`` so foreign keys resolve against the core tables.

* ``crowd_drafts``: the editor's autosaved, not yet submitted trajectory for one instruction of
  one assignment; ``rev`` grows by one on every save so that a stale tab cannot silently
  overwrite a newer draft (optimistic concurrency, see app/services/drafts.py).
* ``crowd_invites``: invite links (``/start?invite=CODE``) for a lab's own participants, with an
  optional cap on how many sessions one code may open and an optional expiry.

What the session flow needs besides these lives in C's ``crowd_sessions`` row: ``stage``,
``preview``, the marketplace ids (``platform``, ``external_session``, ``external_study``,
``return_url``) and, in ``meta``, the token nonce, the tutorial result and the completion code.
"""

from __future__ import annotations

from datetime import datetime
from typing import Any

from sqlalchemy import Boolean, CheckConstraint, ForeignKey, Integer, String, UniqueConstraint
from sqlalchemy.orm import Mapped, mapped_column

from app.models import Base, utcnow


class Draft(Base):
    """Autosaved waypoints (named wire form, part frame) for (assignment, instruction)."""

    __tablename__ = "crowd_drafts"

    id: Mapped[int] = mapped_column(primary_key=True)
    assignment_id: Mapped[int] = mapped_column(
        ForeignKey("assignments.id", ondelete="CASCADE"), index=True
    )
    instruction_id: Mapped[int] = mapped_column(ForeignKey("instructions.id", ondelete="CASCADE"))
    #: ``[{"gripper": "open", "t": [x, y, z], "q": [x, y, z, w]}, ...]`` as validated.
    waypoints: Mapped[list[Any]] = mapped_column()
    rev: Mapped[int] = mapped_column(Integer, default=1)
    saved_at: Mapped[datetime] = mapped_column(default=utcnow)

    __table_args__ = (
        UniqueConstraint("assignment_id", "instruction_id"),
        CheckConstraint("rev >= 1", name="rev"),
    )


class Invite(Base):
    """An invite code; ``max_sessions`` NULL means unlimited, 1 means a personal link."""

    __tablename__ = "crowd_invites"

    id: Mapped[int] = mapped_column(primary_key=True)
    code: Mapped[str] = mapped_column(String(64), unique=True)
    label: Mapped[str] = mapped_column(String(200), default="")
    max_sessions: Mapped[int | None] = mapped_column(Integer)
    sessions_started: Mapped[int] = mapped_column(Integer, default=0)
    revoked: Mapped[bool] = mapped_column(Boolean, default=False)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    expires_at: Mapped[datetime | None] = mapped_column()

    __table_args__ = (
        CheckConstraint("max_sessions IS NULL OR max_sessions >= 1", name="max_sessions"),
        CheckConstraint("sessions_started >= 0", name="sessions_started"),
    )
