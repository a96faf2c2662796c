"""Storing a worker's demonstration, exactly once, after server-side validation.

``POST /api/v1/crowd/assignments/{id}/submissions`` lands here. In order:

1. the assignment belongs to the presenting session (404 otherwise), and its row is written
   first (``UPDATE assignments ...``), which serialises submissions to one assignment on both
   backends (PostgreSQL row lock; SQLite write lock), so two concurrent submits cannot both pass
   the checks below;
2. idempotency: a ``submission_key`` (a UUID the editor makes once per submit) that is already
   stored answers with that row (``created = False``, HTTP 200) whatever the state now, so a
   retried or doubled submit stores one demonstration; the key used by another assignment or
   instruction is a 409. The unique constraint on ``demonstrations.submission_key`` backs this
   up: an insert that loses a race is rolled back to a savepoint and the winner is returned;
3. not a preview (403), walkthrough and tutorial done, assignment open (409);
4. the instruction is in this assignment's manual (422) and not yet demonstrated (409);
5. the waypoints pass app/services/waypoints.py (422 with the rule and waypoint that failed).

A rejected submission changes nothing: the draft stays as it was.

The row: ``source = crowd``, ``status = pending`` (quality checks may flag it later), the
worker and assignment, waypoints as contract rows in the part frame, and in ``meta`` the seed the
worker started from and whether the submission differs from it (an unedited seed is one of the
crowd's typical bad demonstrations).
"""

from __future__ import annotations

import uuid
from dataclasses import dataclass
from typing import Any

import numpy as np
from sqlalchemy import select, update
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from app.models import Assignment, CrowdSession, Demonstration
from app.services.crowd_errors import Conflict, Invalid
from app.services.crowd_session import (
    owned_assignment,
    submitted_instructions,
    writable_assignment,
)
from app.services.waypoints import WaypointError, check_waypoints


@dataclass(frozen=True)
class Submitted:
    demonstration: Demonstration
    created: bool


def _key(raw: str) -> str:
    try:
        return str(uuid.UUID(raw))
    except (ValueError, AttributeError, TypeError):
        raise Invalid("submission_key must be a UUID made by the editor") from None


def _existing(db: Session, key: str, a: Assignment, instruction_id: int) -> Submitted | None:
    demo = db.scalar(select(Demonstration).where(Demonstration.submission_key == key))
    if demo is None:
        return None
    if demo.assignment_id != a.id or demo.instruction_id != instruction_id:
        raise Conflict("this submission_key was already used for another demonstration")
    return Submitted(demo, False)


def _unedited(named: list[dict[str, Any]], seed: dict[str, Any] | None) -> bool | None:
    if not seed:
        return None
    seed_wps = seed.get("waypoints") or []
    if len(seed_wps) != len(named):
        return False
    for a, b in zip(named, seed_wps, strict=True):
        if a["gripper"] != b["gripper"]:
            return False
        if not np.allclose(a["t"], b["t"], atol=1e-6) or not np.allclose(a["q"], b["q"], atol=1e-6):
            return False
    return True


def submit(
    db: Session,
    row: CrowdSession,
    assignment_id: int,
    *,
    instruction_id: int,
    submission_key: str,
    waypoints: Any,
    seed: dict[str, Any] | None = None,
) -> Submitted:
    """Validate and store one demonstration (steps above); ``seed`` is the issued seed."""
    a = owned_assignment(db, row, assignment_id)
    key = _key(submission_key)
    db.execute(update(Assignment).where(Assignment.id == a.id).values(state=Assignment.state))
    db.refresh(a)
    found = _existing(db, key, a, instruction_id)
    if found is not None:
        return found
    a = writable_assignment(db, row, assignment_id)
    if instruction_id not in {i.id for i in a.manual.instructions}:
        raise Invalid(f"instruction {instruction_id} is not part of this assignment's manual")
    if instruction_id in submitted_instructions(db, a.id):
        raise Conflict(f"instruction {instruction_id} already has a demonstration from you")
    try:
        named, rows = check_waypoints(waypoints)
    except WaypointError as exc:
        raise Invalid(f"not submitted: {exc}") from None
    meta: dict[str, Any] = {"waypoint_count": len(named)}
    if seed:
        meta["seed"] = seed.get("source")
        meta["unedited_seed"] = _unedited(named, seed)
    demo = Demonstration(
        instruction_id=instruction_id,
        source="crowd",
        worker_id=row.worker_id,
        assignment_id=a.id,
        submission_key=key,
        waypoints=rows.tolist(),
        status="pending",
        meta=meta,
    )
    try:
        with db.begin_nested():
            db.add(demo)
    except IntegrityError:
        found = _existing(db, key, a, instruction_id)
        if found is None:
            raise
        return found
    return Submitted(demo, True)
