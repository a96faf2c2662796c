"""Initial schema: blobs, objects, parts, manuals, instructions, workers, crowd sessions,
assignments, demonstrations (see app/models.py for the meaning of each column).

Revision ID: 0001
Revises: (none)
Create Date: 2026-12-14 02:16:11.239203
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op


revision: str = "0001"
down_revision: str | None = None
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_table(
        "blobs",
        sa.Column("sha256", sa.String(length=64), nullable=False),
        sa.Column("size", sa.Integer(), nullable=False),
        sa.Column("media_type", sa.String(length=100), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.CheckConstraint("size >= 0", name=op.f("ck_blobs_size")),
        sa.PrimaryKeyConstraint("sha256", name=op.f("pk_blobs")),
    )
    op.create_table(
        "workers",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("platform", sa.String(length=20), nullable=False),
        sa.Column("external_id", sa.String(length=200), nullable=False),
        sa.Column("blocked", sa.Boolean(), nullable=False),
        sa.Column("reliability", sa.Float(), nullable=True),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.CheckConstraint(
            "platform IN ('dataset', 'prolific', 'mturk', 'invite')",
            name=op.f("ck_workers_platform"),
        ),
        sa.CheckConstraint(
            "reliability IS NULL OR (reliability >= 0 AND reliability <= 1)",
            name=op.f("ck_workers_reliability"),
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_workers")),
        sa.UniqueConstraint(
            "platform", "external_id", name=op.f("uq_workers_platform_external_id")
        ),
    )
    op.create_table(
        "crowd_sessions",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("token_hash", sa.String(length=64), nullable=False),
        sa.Column("worker_id", sa.Integer(), nullable=True),
        sa.Column("platform", sa.String(length=20), nullable=False),
        sa.Column("external_session", sa.String(length=200), nullable=True),
        sa.Column("external_study", sa.String(length=200), nullable=True),
        sa.Column("return_url", sa.String(length=2000), nullable=True),
        sa.Column("preview", sa.Boolean(), nullable=False),
        sa.Column("stage", sa.String(length=20), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("completed_at", sa.DateTime(timezone=True), nullable=True),
        sa.Column("meta", sa.JSON(), nullable=False),
        sa.CheckConstraint(
            "platform IN ('dataset', 'prolific', 'mturk', 'invite')",
            name=op.f("ck_crowd_sessions_platform"),
        ),
        sa.CheckConstraint(
            "stage IN ('walkthrough', 'tutorial', 'assignments', 'complete')",
            name=op.f("ck_crowd_sessions_stage"),
        ),
        sa.ForeignKeyConstraint(
            ["worker_id"],
            ["workers.id"],
            name=op.f("fk_crowd_sessions_worker_id_workers"),
            ondelete="SET NULL",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_crowd_sessions")),
        sa.UniqueConstraint("token_hash", name=op.f("uq_crowd_sessions_token_hash")),
    )
    op.create_index(
        op.f("ix_crowd_sessions_worker_id"), "crowd_sessions", ["worker_id"], unique=False
    )

    op.create_table(
        "objects",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("key", sa.String(length=200), nullable=False),
        sa.Column("name", sa.String(length=200), nullable=False),
        sa.Column("category", sa.String(length=100), nullable=False),
        sa.Column("fold", sa.Integer(), nullable=False),
        sa.Column("cloud_blob", sa.String(length=64), nullable=False),
        sa.Column("point_count", sa.Integer(), nullable=False),
        sa.Column("cloud_path", sa.String(length=500), nullable=True),
        sa.Column("meta", sa.JSON(), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.CheckConstraint("fold >= 0", name=op.f("ck_objects_fold")),
        sa.CheckConstraint("point_count >= 0", name=op.f("ck_objects_point_count")),
        sa.ForeignKeyConstraint(
            ["cloud_blob"], ["blobs.sha256"], name=op.f("fk_objects_cloud_blob_blobs")
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_objects")),
        sa.UniqueConstraint("key", name=op.f("uq_objects_key")),
    )
    op.create_index(op.f("ix_objects_category"), "objects", ["category"], unique=False)
    op.create_index(op.f("ix_objects_fold"), "objects", ["fold"], unique=False)

    op.create_table(
        "manuals",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("key", sa.String(length=200), nullable=False),
        sa.Column("object_id", sa.Integer(), nullable=False),
        sa.Column("title", sa.String(length=300), nullable=False),
        sa.ForeignKeyConstraint(
            ["object_id"],
            ["objects.id"],
            name=op.f("fk_manuals_object_id_objects"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_manuals")),
        sa.UniqueConstraint("key", name=op.f("uq_manuals_key")),
    )
    op.create_index(op.f("ix_manuals_object_id"), "manuals", ["object_id"], unique=False)

    op.create_table(
        "parts",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("key", sa.String(length=200), nullable=False),
        sa.Column("object_id", sa.Integer(), nullable=False),
        sa.Column("name", sa.String(length=200), nullable=False),
        sa.Column("label", sa.String(length=50), nullable=True),
        sa.Column("cloud_blob", sa.String(length=64), nullable=False),
        sa.Column("point_count", sa.Integer(), nullable=False),
        sa.Column("cloud_path", sa.String(length=500), nullable=True),
        sa.Column("frame_origin", sa.JSON(), nullable=False),
        sa.Column("frame_q", sa.JSON(), nullable=False),
        sa.Column("articulation", sa.JSON(), nullable=True),
        sa.Column("mesh_blob", sa.String(length=64), nullable=True),
        sa.Column("mesh_path", sa.String(length=500), nullable=True),
        sa.Column("meta", sa.JSON(), nullable=False),
        sa.CheckConstraint("point_count >= 0", name=op.f("ck_parts_point_count")),
        sa.ForeignKeyConstraint(
            ["cloud_blob"], ["blobs.sha256"], name=op.f("fk_parts_cloud_blob_blobs")
        ),
        sa.ForeignKeyConstraint(
            ["mesh_blob"], ["blobs.sha256"], name=op.f("fk_parts_mesh_blob_blobs")
        ),
        sa.ForeignKeyConstraint(
            ["object_id"],
            ["objects.id"],
            name=op.f("fk_parts_object_id_objects"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_parts")),
        sa.UniqueConstraint("key", name=op.f("uq_parts_key")),
    )
    op.create_index(op.f("ix_parts_label"), "parts", ["label"], unique=False)
    op.create_index(op.f("ix_parts_object_id"), "parts", ["object_id"], unique=False)

    op.create_table(
        "assignments",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("session_id", sa.Integer(), nullable=False),
        sa.Column("index", sa.Integer(), nullable=False),
        sa.Column("object_id", sa.Integer(), nullable=False),
        sa.Column("manual_id", sa.Integer(), nullable=False),
        sa.Column("state", sa.String(length=20), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("submitted_at", sa.DateTime(timezone=True), nullable=True),
        sa.CheckConstraint(
            "state IN ('open', 'submitted', 'expired')", name=op.f("ck_assignments_state")
        ),
        sa.CheckConstraint('"index" >= 0', name=op.f("ck_assignments_index")),
        sa.ForeignKeyConstraint(
            ["manual_id"],
            ["manuals.id"],
            name=op.f("fk_assignments_manual_id_manuals"),
            ondelete="CASCADE",
        ),
        sa.ForeignKeyConstraint(
            ["object_id"],
            ["objects.id"],
            name=op.f("fk_assignments_object_id_objects"),
            ondelete="CASCADE",
        ),
        sa.ForeignKeyConstraint(
            ["session_id"],
            ["crowd_sessions.id"],
            name=op.f("fk_assignments_session_id_crowd_sessions"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_assignments")),
        sa.UniqueConstraint("session_id", "index", name=op.f("uq_assignments_session_id_index")),
    )
    op.create_index(op.f("ix_assignments_manual_id"), "assignments", ["manual_id"], unique=False)
    op.create_index(op.f("ix_assignments_object_id"), "assignments", ["object_id"], unique=False)

    op.create_table(
        "instructions",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("key", sa.String(length=200), nullable=False),
        sa.Column("manual_id", sa.Integer(), nullable=False),
        sa.Column("step", sa.Integer(), nullable=False),
        sa.Column("text", sa.Text(), nullable=False),
        sa.Column("part_id", sa.Integer(), nullable=False),
        sa.CheckConstraint("step >= 1", name=op.f("ck_instructions_step")),
        sa.ForeignKeyConstraint(
            ["manual_id"],
            ["manuals.id"],
            name=op.f("fk_instructions_manual_id_manuals"),
            ondelete="CASCADE",
        ),
        sa.ForeignKeyConstraint(
            ["part_id"],
            ["parts.id"],
            name=op.f("fk_instructions_part_id_parts"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_instructions")),
        sa.UniqueConstraint("key", name=op.f("uq_instructions_key")),
        sa.UniqueConstraint("manual_id", "step", name=op.f("uq_instructions_manual_id_step")),
    )
    op.create_index(op.f("ix_instructions_part_id"), "instructions", ["part_id"], unique=False)

    op.create_table(
        "demonstrations",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("key", sa.String(length=200), nullable=False),
        sa.Column("instruction_id", sa.Integer(), nullable=False),
        sa.Column("source", sa.String(length=20), nullable=False),
        sa.Column("worker_id", sa.Integer(), nullable=True),
        sa.Column("assignment_id", sa.Integer(), nullable=True),
        sa.Column("submission_key", sa.String(length=64), nullable=True),
        sa.Column("waypoints", sa.JSON(), nullable=False),
        sa.Column("status", sa.String(length=20), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("meta", sa.JSON(), nullable=False),
        sa.CheckConstraint(
            "source IN ('crowd', 'expert', 'seed', 'model')", name=op.f("ck_demonstrations_source")
        ),
        sa.CheckConstraint(
            "status IN ('pending', 'accepted', 'rejected', 'flagged')",
            name=op.f("ck_demonstrations_status"),
        ),
        sa.ForeignKeyConstraint(
            ["assignment_id"],
            ["assignments.id"],
            name=op.f("fk_demonstrations_assignment_id_assignments"),
            ondelete="SET NULL",
        ),
        sa.ForeignKeyConstraint(
            ["instruction_id"],
            ["instructions.id"],
            name=op.f("fk_demonstrations_instruction_id_instructions"),
            ondelete="CASCADE",
        ),
        sa.ForeignKeyConstraint(
            ["worker_id"],
            ["workers.id"],
            name=op.f("fk_demonstrations_worker_id_workers"),
            ondelete="SET NULL",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_demonstrations")),
        sa.UniqueConstraint("key", name=op.f("uq_demonstrations_key")),
        sa.UniqueConstraint("submission_key", name=op.f("uq_demonstrations_submission_key")),
    )
    op.create_index(
        op.f("ix_demonstrations_assignment_id"), "demonstrations", ["assignment_id"], unique=False
    )
    op.create_index(
        op.f("ix_demonstrations_instruction_id"), "demonstrations", ["instruction_id"], unique=False
    )
    op.create_index(
        op.f("ix_demonstrations_instruction_id_source_status"),
        "demonstrations",
        ["instruction_id", "source", "status"],
        unique=False,
    )
    op.create_index(
        op.f("ix_demonstrations_worker_id"), "demonstrations", ["worker_id"], unique=False
    )


def downgrade() -> None:
    op.drop_index(op.f("ix_demonstrations_worker_id"), table_name="demonstrations")
    op.drop_index(
        op.f("ix_demonstrations_instruction_id_source_status"), table_name="demonstrations"
    )
    op.drop_index(op.f("ix_demonstrations_instruction_id"), table_name="demonstrations")
    op.drop_index(op.f("ix_demonstrations_assignment_id"), table_name="demonstrations")

    op.drop_table("demonstrations")
    op.drop_index(op.f("ix_instructions_part_id"), table_name="instructions")

    op.drop_table("instructions")
    op.drop_index(op.f("ix_assignments_object_id"), table_name="assignments")
    op.drop_index(op.f("ix_assignments_manual_id"), table_name="assignments")

    op.drop_table("assignments")
    op.drop_index(op.f("ix_parts_object_id"), table_name="parts")
    op.drop_index(op.f("ix_parts_label"), table_name="parts")

    op.drop_table("parts")
    op.drop_index(op.f("ix_manuals_object_id"), table_name="manuals")

    op.drop_table("manuals")
    op.drop_index(op.f("ix_objects_fold"), table_name="objects")
    op.drop_index(op.f("ix_objects_category"), table_name="objects")

    op.drop_table("objects")
    op.drop_index(op.f("ix_crowd_sessions_worker_id"), table_name="crowd_sessions")

    op.drop_table("crowd_sessions")
    op.drop_table("workers")
    op.drop_table("blobs")
