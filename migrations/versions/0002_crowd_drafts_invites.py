"""Crowd-only tables: editor drafts and invite links (see app/crowd_models.py).

Revision ID: 0002_crowd
Revises: 0001
Create Date: 2026-12-14 02:40:00
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0002_crowd"
down_revision: str | None = "0001"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_table(
        "crowd_drafts",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("assignment_id", sa.Integer(), nullable=False),
        sa.Column("instruction_id", sa.Integer(), nullable=False),
        sa.Column("waypoints", sa.JSON(), nullable=False),
        sa.Column("rev", sa.Integer(), nullable=False),
        sa.Column("saved_at", sa.DateTime(timezone=True), nullable=False),
        sa.CheckConstraint("rev >= 1", name=op.f("ck_crowd_drafts_rev")),
        sa.ForeignKeyConstraint(
            ["assignment_id"],
            ["assignments.id"],
            name=op.f("fk_crowd_drafts_assignment_id_assignments"),
            ondelete="CASCADE",
        ),
        sa.ForeignKeyConstraint(
            ["instruction_id"],
            ["instructions.id"],
            name=op.f("fk_crowd_drafts_instruction_id_instructions"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_crowd_drafts")),
        sa.UniqueConstraint(
            "assignment_id",
            "instruction_id",
            name=op.f("uq_crowd_drafts_assignment_id_instruction_id"),
        ),
    )
    op.create_index(
        op.f("ix_crowd_drafts_assignment_id"), "crowd_drafts", ["assignment_id"], unique=False
    )
    op.create_table(
        "crowd_invites",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("code", sa.String(length=64), nullable=False),
        sa.Column("label", sa.String(length=200), nullable=False),
        sa.Column("max_sessions", sa.Integer(), nullable=True),
        sa.Column("sessions_started", sa.Integer(), nullable=False),
        sa.Column("revoked", sa.Boolean(), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("expires_at", sa.DateTime(timezone=True), nullable=True),
        sa.CheckConstraint(
            "max_sessions IS NULL OR max_sessions >= 1", name=op.f("ck_crowd_invites_max_sessions")
        ),
        sa.CheckConstraint(
            "sessions_started >= 0", name=op.f("ck_crowd_invites_sessions_started")
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_crowd_invites")),
        sa.UniqueConstraint("code", name=op.f("uq_crowd_invites_code")),
    )


def downgrade() -> None:
    op.drop_table("crowd_invites")
    op.drop_index(op.f("ix_crowd_drafts_assignment_id"), table_name="crowd_drafts")
    op.drop_table("crowd_drafts")
