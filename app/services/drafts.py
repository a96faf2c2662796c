"""Autosaved editor drafts: one per (assignment, instruction), optimistic concurrency by ``rev``.

The editor saves the trajectory it is editing a moment after every change (and keeps a copy in
localStorage), so a reload, a crash or a closed tab resumes where the worker was. ``rev`` is the
editor's own counter, bumped on every local change (webclient/src/core/drafts.ts), so a later
edit always carries a larger number:

* no draft stored yet: it is stored with the sent ``rev``;
* ``rev`` at least the stored one: the draft is replaced (an equal rev is a retried save);
* a smaller ``rev``: a stale tab is saving over newer work; 409 with the stored draft
  (``current``) so that the editor can reload it instead of silently overwriting it.

Drafts are checked by the same rules as submissions (app/services/waypoints.py) except that
0 or 1 waypoints are allowed (work in progress). A draft is kept after its instruction is
submitted (it is what the worker saw) but can no longer change.
"""

from __future__ import annotations

from typing import Any

from sqlalchemy import select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from app.crowd_models import Draft
from app.models import Assignment, utcnow
from app.services.crowd_errors import Conflict, Invalid
from app.services.crowd_session import instruction_in, submitted_instructions
from app.services.waypoints import WaypointError, check_waypoints


def draft_json(d: Draft) -> dict[str, Any]:
    return {
        "instruction_id": d.instruction_id,
        "waypoints": d.waypoints,
        "rev": d.rev,
        "saved_at": d.saved_at.isoformat(),
    }


def list_drafts(db: Session, a: Assignment) -> list[Draft]:
    """The assignment's drafts, by instruction id."""
    return list(
        db.scalars(
            select(Draft).where(Draft.assignment_id == a.id).order_by(Draft.instruction_id)
        ).all()
    )


def save_draft(
    db: Session, a: Assignment, *, instruction_id: int, waypoints: Any, rev: int
) -> Draft:
    """Store the editor's draft (rules above); Invalid (422) or Conflict (409) otherwise."""
    instruction_in(a.manual, instruction_id)
    if instruction_id in submitted_instructions(db, a.id):
        raise Conflict(f"instruction {instruction_id} is already submitted; its draft is final")
    try:
        named, _ = check_waypoints(waypoints, min_count=0)
    except WaypointError as exc:
        raise Invalid(f"draft not saved: {exc}") from None
    query = select(Draft).where(Draft.assignment_id == a.id, Draft.instruction_id == instruction_id)
    stored = db.scalar(query.with_for_update())
    if stored is None:
        try:
            with db.begin_nested():
                stored = Draft(
                    assignment_id=a.id,
                    instruction_id=instruction_id,
                    waypoints=named,
                    rev=rev,
                    saved_at=utcnow(),
                )
                db.add(stored)
        except IntegrityError:
            current = db.scalar(query)
            assert current is not None
            raise Conflict(
                "another tab saved this draft at the same moment", current=draft_json(current)
            ) from None
        return stored
    if rev < stored.rev:
        raise Conflict(
            f"a newer version of this draft was saved from another tab (rev {stored.rev}, "
            f"yours {rev}); reload to continue from it",
            current=draft_json(stored),
        )
    stored.waypoints = named
    stored.rev = rev
    stored.saved_at = utcnow()
    db.flush()
    return stored
