"""A worker's visit from marketplace entry to completion (the crowd session flow).

Stages, in order (``crowd_sessions.stage``): ``walkthrough`` (the paper's 20-second video, here a
guided tour) -> ``tutorial`` (a task that checks the worker can move a waypoint and toggle the
gripper, app/services/tutorial.py) -> ``assignments`` (N objects with their manuals, chosen by
app/services/assignment.py when the session starts) -> ``complete`` (the marketplace hand-off of
app/services/marketplace.py). An MTurk preview session starts, and stays, at ``assignments``
with ``preview`` set: everything can be looked at and nothing written.

Tokens: the bearer token is ``HMAC-SHA256(SECRET_KEY, nonce)`` (base64url) with a random nonce
kept in ``meta``; the table stores only its sha256 (app/core/security.py). Re-opening the same
marketplace link (same worker and attempt) therefore finds the same session and hands out the
same token again, which a stored-digest-only design could not do, and a database dump alone
still yields no working token.
"""

from __future__ import annotations

import base64
import hashlib
import hmac
import secrets
import time
from dataclasses import dataclass
from datetime import datetime, timedelta
from typing import Any

from sqlalchemy import func, select
from sqlalchemy.exc import IntegrityError, OperationalError
from sqlalchemy.orm import Session, attributes

from app.core.security import hash_token
from app.crowd_models import Invite
from app.crowd_settings import CrowdSettings
from app.models import (
    Assignment,
    CrowdSession,
    Demonstration,
    Instruction,
    Manual,
    Object,
    Worker,
    utcnow,
)
from app.services import assignment as policy
from app.services.crowd_errors import (
    Conflict,
    Forbidden,
    Gone,
    NotFound,
    NoWork,
    PreviewOnly,
    Unauthorized,
)
from app.services.marketplace import (
    Completion,
    Entry,
    completion_for,
    derived_code,
    new_invite_code,
)

START_ATTEMPTS = 4


@dataclass(frozen=True)
class Started:
    """A started (or resumed) session and the bearer token that opens it."""

    session: CrowdSession
    token: str
    resumed: bool


def session_token(secret_key: str, nonce: str) -> str:
    """The bearer token of a session from the service secret and the session's nonce."""
    mac = hmac.new(secret_key.encode(), b"crowd-session\x1f" + nonce.encode(), hashlib.sha256)
    return base64.urlsafe_b64encode(mac.digest()).rstrip(b"=").decode()


def authenticate(db: Session, token: str | None) -> CrowdSession:
    """The session a presented ``X-Session-Token`` opens; :class:`Unauthorized` otherwise."""
    if not token:
        raise Unauthorized("send the session token of /start in the X-Session-Token header")
    row = db.scalar(select(CrowdSession).where(CrowdSession.token_hash == hash_token(token)))
    if row is None:
        raise Unauthorized("this session token is not valid; open the task link again")
    if row.worker is not None and row.worker.blocked:
        raise Forbidden("this worker account is blocked")
    return row


def create_invite(
    db: Session,
    *,
    label: str = "",
    max_sessions: int | None = None,
    expires_at: datetime | None = None,
    code: str | None = None,
) -> Invite:
    """A new invite link record; ``max_sessions=1`` makes a personal link (resumable)."""
    invite = Invite(
        code=code or new_invite_code(),
        label=label,
        max_sessions=max_sessions,
        expires_at=expires_at,
    )
    db.add(invite)
    db.flush()
    return invite


TRIAL_INVITE = "demo-trial"


def trial_invite(db: Session) -> Invite:
    """The shared development invite (no cap); created on first use."""
    found = db.scalar(select(Invite).where(Invite.code == TRIAL_INVITE))
    if found is not None:
        return found
    try:
        with db.begin_nested():
            found = create_invite(db, label="development trial link", code=TRIAL_INVITE)
    except IntegrityError:
        found = db.scalar(select(Invite).where(Invite.code == TRIAL_INVITE))
        assert found is not None
    return found


def _worker(db: Session, platform: str, external_id: str) -> Worker:
    """Get or create the worker row; a concurrent creator wins gracefully."""
    query = select(Worker).where(Worker.platform == platform, Worker.external_id == external_id)
    row = db.scalar(query)
    if row is not None:
        return row
    try:
        with db.begin_nested():
            row = Worker(platform=platform, external_id=external_id)
            db.add(row)
    except IntegrityError:
        row = db.scalar(query)
        assert row is not None
    return row


def _invite_attempt(db: Session, entry: Entry, hint: str | None, now: datetime) -> str:
    """The worker/attempt id for an invite entry; checks the invite (404, 410)."""
    invite = db.scalar(select(Invite).where(Invite.code == entry.study).with_for_update())
    if invite is None:
        raise NotFound("this invite link is not valid; ask for a new one")
    if invite.max_sessions == 1:
        attempt = invite.code
    elif hint and hint.startswith(invite.code + ":"):
        attempt = hint
    else:
        attempt = f"{invite.code}:{secrets.token_hex(8)}"
    known = db.scalar(
        select(func.count())
        .select_from(CrowdSession)
        .where(CrowdSession.platform == "invite", CrowdSession.external_session == attempt)
    )
    if known:
        return attempt
    if invite.revoked:
        raise Gone("this invite link has been withdrawn")
    if invite.expires_at is not None and invite.expires_at <= now:
        raise Gone("this invite link has expired")
    if invite.max_sessions is not None and invite.sessions_started >= invite.max_sessions:
        raise Gone("this invite link has already been used as often as it allows")
    invite.sessions_started += 1
    return attempt


def _new_session(
    entry: Entry, worker: Worker | None, attempt: str, secret_key: str
) -> tuple[CrowdSession, str]:
    nonce = secrets.token_urlsafe(24)
    token = session_token(secret_key, nonce)
    row = CrowdSession(
        token_hash=hash_token(token),
        worker_id=worker.id if worker else None,
        platform=entry.platform,
        external_session=attempt,
        external_study=entry.study,
        return_url=entry.submit_to,
        preview=entry.preview,
        stage="assignments" if entry.preview else "walkthrough",
        meta={"nonce": nonce},
    )
    return row, token


def _add_assignments(db: Session, row: CrowdSession, manuals: list[policy.ManualTasks]) -> None:
    for index, m in enumerate(manuals):
        db.add(
            Assignment(
                session_id=row.id,
                index=index,
                object_id=m.object_id,
                manual_id=m.manual_id,
                state="open",
            )
        )
    db.flush()
    db.refresh(row, ["assignments"])


def _start_once(
    db: Session, entry: Entry, *, secret_key: str, cfg: CrowdSettings, hint: str | None
) -> Started:
    now = utcnow()
    if entry.preview:
        existing = db.scalar(
            select(CrowdSession)
            .where(
                CrowdSession.platform == entry.platform,
                CrowdSession.preview.is_(True),
                CrowdSession.external_study == entry.study,
            )
            .order_by(CrowdSession.id)
        )
        if existing is not None:
            return Started(existing, session_token(secret_key, existing.meta["nonce"]), True)
        row, token = _new_session(entry, None, entry.attempt, secret_key)
        db.add(row)
        db.flush()
        _add_assignments(db, row, policy.preview_manuals(db, size=cfg.crowd_session_size))
        return Started(row, token, False)

    if entry.platform == "invite":
        attempt = _invite_attempt(db, entry, hint, now)
        worker = _worker(db, "invite", attempt)
    else:
        attempt = entry.attempt
        assert entry.worker_id is not None
        worker = _worker(db, entry.platform, entry.worker_id)
    if worker.blocked:
        raise Forbidden("this worker account is blocked from new tasks")
    policy.lock_worker(db, worker.id)
    existing = db.scalar(
        select(CrowdSession).where(
            CrowdSession.worker_id == worker.id,
            CrowdSession.platform == entry.platform,
            CrowdSession.external_session == attempt,
        )
    )
    if existing is not None:
        return Started(existing, session_token(secret_key, existing.meta["nonce"]), True)
    manuals = policy.choose(
        db,
        worker_id=worker.id,
        size=cfg.crowd_session_size,
        target=cfg.crowd_target_per_task,
        now=now,
        ttl=timedelta(hours=cfg.crowd_session_ttl_hours),
    )
    if not manuals:
        raise NoWork(
            "there are no tasks left for you right now (every task has enough demonstrations, "
            "or you have done them all); please return the study or HIT"
        )
    row, token = _new_session(entry, worker, attempt, secret_key)
    db.add(row)
    db.flush()
    _add_assignments(db, row, manuals)
    return Started(row, token, False)


def _retryable(exc: OperationalError) -> bool:
    code = getattr(exc.orig, "sqlstate", None)
    return code in ("40P01", "40001")  # deadlock detected, serialization failure


def start_session(
    db: Session,
    entry: Entry,
    *,
    secret_key: str,
    cfg: CrowdSettings,
    hint: str | None = None,
) -> Started:
    """Start (or resume) the session of a marketplace entry, allocating its assignments.

    Commits. Retries the whole transaction when PostgreSQL aborts it as a deadlock victim
    (see app/services/assignment.py). Raises :class:`NoWork` when nothing can be assigned.
    """
    for attempt in range(START_ATTEMPTS):
        try:
            started = _start_once(db, entry, secret_key=secret_key, cfg=cfg, hint=hint)
            db.commit()
            return started
        except OperationalError as exc:
            db.rollback()
            if not _retryable(exc) or attempt == START_ATTEMPTS - 1:
                raise
            time.sleep(0.05 * (attempt + 1))
        except BaseException:
            db.rollback()
            raise
    raise AssertionError("unreachable")


def _require_writable(row: CrowdSession) -> None:
    if row.preview:
        raise PreviewOnly("this is a preview: accept the HIT to start working")


def advance_walkthrough(db: Session, row: CrowdSession) -> CrowdSession:
    """Walkthrough seen: move to the tutorial (idempotent once past it)."""
    _require_writable(row)
    if row.stage == "walkthrough":
        row.stage = "tutorial"
        db.flush()
    return row


def tutorial_pending(row: CrowdSession) -> bool:
    """True when the tutorial is the current stage; False once passed; errors before it."""
    _require_writable(row)
    if row.stage == "walkthrough":
        raise Conflict("watch the walkthrough before the tutorial")
    return row.stage == "tutorial"


def pass_tutorial(db: Session, row: CrowdSession, result: dict[str, Any]) -> CrowdSession:
    """Tutorial passed (checked by the caller): move to the assignments (idempotent)."""
    _require_writable(row)
    if row.stage == "walkthrough":
        raise Conflict("watch the walkthrough before the tutorial")
    if row.stage == "tutorial":
        row.stage = "assignments"
        row.meta = {**row.meta, "tutorial": result}
        attributes.flag_modified(row, "meta")
        db.flush()
    return row


def submitted_instructions(db: Session, assignment_id: int) -> set[int]:
    """Instruction ids that already have a demonstration from this assignment."""
    return set(
        db.scalars(
            select(Demonstration.instruction_id).where(Demonstration.assignment_id == assignment_id)
        ).all()
    )


def owned_assignment(db: Session, row: CrowdSession, assignment_id: int) -> Assignment:
    """The session's assignment ``assignment_id``; 404 when it is not this session's."""
    a = db.get(Assignment, assignment_id)
    if a is None or a.session_id != row.id:
        raise NotFound(f"assignment {assignment_id} is not part of this session")
    return a


def writable_assignment(db: Session, row: CrowdSession, assignment_id: int) -> Assignment:
    """As :func:`owned_assignment`, and open for work (not preview, stage, state)."""
    a = owned_assignment(db, row, assignment_id)
    _require_writable(row)
    if row.stage in ("walkthrough", "tutorial"):
        raise Conflict("finish the walkthrough and the tutorial first")
    if a.state != "open":
        raise Conflict(f"assignment {assignment_id} is already {a.state}")
    return a


def complete_assignment(
    db: Session, row: CrowdSession, assignment_id: int, *, secret_key: str, cfg: CrowdSettings
) -> CrowdSession:
    """Close an assignment whose instructions are all demonstrated; finish the session after
    the last one. Idempotent for an assignment already submitted."""
    a = owned_assignment(db, row, assignment_id)
    _require_writable(row)
    if a.state == "open":
        if row.stage != "assignments":
            raise Conflict("finish the walkthrough and the tutorial first")
        needed = [i.id for i in a.manual.instructions]
        missing = [i for i in needed if i not in submitted_instructions(db, a.id)]
        if missing:
            raise Conflict(
                f"{len(missing)} of {len(needed)} instructions of this manual still need a "
                "demonstration",
                missing_instruction_ids=missing,
            )
        a.state = "submitted"
        a.submitted_at = utcnow()
    db.flush()
    if row.stage == "assignments" and all(x.state != "open" for x in row.assignments):
        row.stage = "complete"
        row.completed_at = utcnow()
        row.meta = {**row.meta, "completion_code": completion_code(row, secret_key, cfg)}
        attributes.flag_modified(row, "meta")
        db.flush()
    return row


def completion_code(row: CrowdSession, secret_key: str, cfg: CrowdSettings) -> str:
    """Prolific: the study's code (configured or derived from STUDY_ID); else per session."""
    if row.platform == "prolific":
        return cfg.prolific_completion_code or derived_code(
            secret_key, "prolific", row.external_study or ""
        )
    return derived_code(secret_key, "session", str(row.id), row.meta.get("nonce", ""))


def completion(row: CrowdSession, cfg: CrowdSettings) -> Completion:
    """The hand-off object of the session JSON (empty until the session is complete)."""
    kind = row.platform if row.platform in ("prolific", "mturk", "invite") else "invite"
    code = row.meta.get("completion_code") if row.stage == "complete" else None
    if code is None:
        return Completion(kind, None, None, None)  # type: ignore[arg-type]
    return completion_for(
        platform=kind,  # type: ignore[arg-type]
        code=code,
        attempt=row.external_session or "",
        submit_to=row.return_url,
        prolific_url=cfg.prolific_completion_url,
    )


def session_json(row: CrowdSession, token: str, cfg: CrowdSettings) -> dict[str, Any]:
    """The ``GET /api/v1/crowd/session`` document (docs/crowd-api.md)."""
    items = []
    current = None
    for a in row.assignments:
        manual: Manual = a.manual
        items.append(
            {
                "id": a.id,
                "index": a.index,
                "object_id": a.object_id,
                "object_name": a.object.name,
                "manual": manual.key,
                "title": manual.title,
                "state": "open" if a.state == "open" else "submitted",
                "instruction_count": len(manual.instructions),
            }
        )
        if current is None and a.state == "open":
            current = a.index
    done = sum(1 for a in row.assignments if a.state != "open")
    return {
        "token": token,
        "preview": row.preview,
        "platform": row.platform,
        "stage": row.stage,
        "assignments": items,
        "current": current,
        "progress": {"done": done, "total": len(row.assignments)},
        "completion": completion(row, cfg).as_json(),
    }


def token_of(row: CrowdSession, secret_key: str) -> str:
    """The session's bearer token (recomputed from its nonce)."""
    return session_token(secret_key, row.meta["nonce"])


def instruction_in(manual: Manual, instruction_id: int) -> Instruction:
    """The manual's instruction ``instruction_id``; 404 when it is not in this manual."""
    for ins in manual.instructions:
        if ins.id == instruction_id:
            return ins
    raise NotFound(f"instruction {instruction_id} is not in this manual")


def tutorial_manual(db: Session, cfg: CrowdSettings) -> Manual:
    """The manual of the tutorial task: of ``crowd_tutorial_object`` if set, else of the
    object with the smallest id that has a manual with instructions."""
    q = select(Manual).join(Instruction, Instruction.manual_id == Manual.id)
    if cfg.crowd_tutorial_object:
        q = q.join(Object, Object.id == Manual.object_id).where(
            Object.name == cfg.crowd_tutorial_object
        )
    manual = db.scalar(q.order_by(Manual.object_id, Manual.id).limit(1))
    if manual is None:
        raise NoWork("no object with a manual is loaded yet, so there is no tutorial")
    return manual


def task_json(*, task_id: int, state: str, manual: Manual, submitted: set[int]) -> dict[str, Any]:
    """The assignment-shaped task document: object, parts with frames, manual, instructions."""
    obj = manual.object
    return {
        "id": task_id,
        "state": state,
        "object": {
            "id": obj.id,
            "name": obj.name,
            "category": obj.category,
            "cloud_url": f"/api/v1/objects/{obj.id}/cloud",
            "point_count": obj.point_count,
        },
        "parts": [
            {
                "id": p.id,
                "name": p.name,
                "label": p.label,
                "cloud_url": f"/api/v1/parts/{p.id}/cloud",
                "point_count": p.point_count,
                "frame": {"origin": list(p.frame_origin), "q": list(p.frame_q)},
                "articulation": p.articulation,
                "mesh_url": f"/api/v1/parts/{p.id}/mesh" if p.mesh_blob else None,
            }
            for p in obj.parts
        ],
        "manual": {"key": manual.key, "title": manual.title},
        "instructions": [
            {
                "id": i.id,
                "step": i.step,
                "text": i.text,
                "part_id": i.part_id,
                "submitted": i.id in submitted,
            }
            for i in manual.instructions
        ],
    }
