"""Which objects and manuals a worker's session gets (the assignment policy).

A *task* is one instruction of one manual (the paper's pair (p_i, l_i)); an *assignment* is an
object with its whole manual, as in the paper's sessions ("10 assignments where each consists
of an object and a manual to be followed"). The policy, applied when a session starts:

1. **Never the same instruction twice** for a worker: a manual is out if any of its
   instructions was in an earlier assignment of this worker (any session, any state) or already
   has a demonstration by this worker (e.g. imported from a dataset).
2. **Fewest good demonstrations first**. The *load* of an instruction is its number of good
   crowd demonstrations plus its open reservations. *Good* means ``source = crowd`` and
   ``status`` ``accepted`` or ``pending`` (pending = not yet reviewed and not flagged: DTW-MT
   quality checks move doubtful ones to ``flagged``, reviewers to ``rejected``; neither counts).
   Expert and model demonstrations do not count: the target is about what the crowd supplies.
   A *reservation* is an instruction of an open assignment of a live session (not preview, not
   complete, younger than ``crowd_session_ttl_hours``) that has no demonstration from that
   assignment yet. Manuals are ranked by the smallest load of their instructions, then the mean
   load, then id.
3. **A target per task** (``crowd_target_per_task``): a manual is handed out only while at least
   one of its instructions is below the target, counting reservations, so that a task is not
   over-collected by workers who started at the same time.

Consistency when several workers start at once (no double-booking):

* the worker's row is written first (``UPDATE workers ...``): on PostgreSQL that row lock
  serialises two tabs of one worker; on SQLite the first write takes the database's write lock
  for the rest of the transaction, which is ``BEGIN IMMEDIATE`` semantics (every later read sees
  the latest committed reservations and nobody else can commit in between);
* on PostgreSQL the candidate manuals are then locked in ranking order with
  ``SELECT ... FOR UPDATE SKIP LOCKED`` a few at a time: a manual another session is allocating
  right now is skipped rather than waited for, and the loads of the locked manuals are counted
  again *after* the lock is held (READ COMMITTED sees what the lock holder committed). If that
  leaves the session short, the skipped manuals are locked with a blocking ``FOR UPDATE`` (in id
  order) and recounted; a deadlock there (two sessions each holding what the other waits for)
  aborts one transaction, and :func:`app.services.crowd_session.start_session` retries it.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from datetime import datetime, timedelta

from sqlalchemy import exists, func, select, update
from sqlalchemy.orm import Session

from app.models import Assignment, CrowdSession, Demonstration, Instruction, Manual, Worker

GOOD_STATUSES = ("accepted", "pending")


@dataclass(frozen=True)
class ManualTasks:
    """A candidate assignment: a manual, its object and the ids of its instructions."""

    manual_id: int
    object_id: int
    instruction_ids: tuple[int, ...]


def rank_manuals(
    manuals: Iterable[ManualTasks],
    load: Mapping[int, int],
    *,
    target: int,
    exclude: set[int],
) -> list[ManualTasks]:
    """Eligible manuals, most needed first (pure; the policy's steps 1-3 above).

    ``load`` maps instruction id -> good demonstrations + reservations (missing = 0);
    ``exclude`` holds the instruction ids the worker has had before.
    """
    ranked = []
    for m in manuals:
        if not m.instruction_ids or exclude.intersection(m.instruction_ids):
            continue
        loads = [load.get(i, 0) for i in m.instruction_ids]
        if min(loads) >= target:
            continue
        ranked.append(((min(loads), sum(loads) / len(loads), m.manual_id), m))
    ranked.sort(key=lambda pair: pair[0])
    return [m for _, m in ranked]


def all_manuals(db: Session) -> list[ManualTasks]:
    """Every manual with at least one instruction, in id order."""
    rows = db.execute(
        select(Manual.id, Manual.object_id, Instruction.id)
        .join(Instruction, Instruction.manual_id == Manual.id)
        .order_by(Manual.id, Instruction.step)
    ).all()
    grouped: dict[tuple[int, int], list[int]] = defaultdict(list)
    for manual_id, object_id, instruction_id in rows:
        grouped[(manual_id, object_id)].append(instruction_id)
    return [ManualTasks(m, o, tuple(ids)) for (m, o), ids in grouped.items()]


def good_counts(db: Session, instruction_ids: Sequence[int] | None = None) -> dict[int, int]:
    """Good crowd demonstrations per instruction (see the module docstring)."""
    q = (
        select(Demonstration.instruction_id, func.count())
        .where(Demonstration.source == "crowd", Demonstration.status.in_(GOOD_STATUSES))
        .group_by(Demonstration.instruction_id)
    )
    if instruction_ids is not None:
        q = q.where(Demonstration.instruction_id.in_(instruction_ids))
    return {int(i): int(n) for i, n in db.execute(q).all()}


def reserved_counts(
    db: Session,
    *,
    now: datetime,
    ttl: timedelta,
    instruction_ids: Sequence[int] | None = None,
) -> dict[int, int]:
    """Open reservations per instruction (see the module docstring)."""
    done = exists().where(
        Demonstration.assignment_id == Assignment.id,
        Demonstration.instruction_id == Instruction.id,
    )
    q = (
        select(Instruction.id, func.count())
        .select_from(Assignment)
        .join(CrowdSession, CrowdSession.id == Assignment.session_id)
        .join(Instruction, Instruction.manual_id == Assignment.manual_id)
        .where(
            Assignment.state == "open",
            CrowdSession.preview.is_(False),
            CrowdSession.stage != "complete",
            CrowdSession.created_at > now - ttl,
            ~done,
        )
        .group_by(Instruction.id)
    )
    if instruction_ids is not None:
        q = q.where(Instruction.id.in_(instruction_ids))
    return {int(i): int(n) for i, n in db.execute(q).all()}


def loads(
    db: Session, *, now: datetime, ttl: timedelta, instruction_ids: Sequence[int] | None = None
) -> dict[int, int]:
    """Good demonstrations + reservations per instruction."""
    out: dict[int, int] = defaultdict(int)
    for counts in (
        good_counts(db, instruction_ids),
        reserved_counts(db, now=now, ttl=ttl, instruction_ids=instruction_ids),
    ):
        for i, n in counts.items():
            out[i] += n
    return dict(out)


def seen_instructions(db: Session, worker_id: int) -> set[int]:
    """Instruction ids this worker was assigned before or demonstrated."""
    assigned = db.scalars(
        select(Instruction.id)
        .join(Assignment, Assignment.manual_id == Instruction.manual_id)
        .join(CrowdSession, CrowdSession.id == Assignment.session_id)
        .where(CrowdSession.worker_id == worker_id)
    ).all()
    demonstrated = db.scalars(
        select(Demonstration.instruction_id).where(Demonstration.worker_id == worker_id)
    ).all()
    return set(assigned) | set(demonstrated)


def lock_worker(db: Session, worker_id: int) -> None:
    """Write the worker's row: a row lock on PostgreSQL, the write lock on SQLite (see above)."""
    db.execute(update(Worker).where(Worker.id == worker_id).values(blocked=Worker.blocked))


def _lock(db: Session, manual_ids: Sequence[int], *, skip_locked: bool) -> list[int]:
    """Lock these manual rows (FOR UPDATE [SKIP LOCKED]); the ids actually locked."""
    if not manual_ids:
        return []
    q = (
        select(Manual.id)
        .where(Manual.id.in_(manual_ids))
        .order_by(Manual.id)
        .with_for_update(skip_locked=skip_locked)
    )
    return list(db.scalars(q).all())


def choose(
    db: Session,
    *,
    worker_id: int,
    size: int,
    target: int,
    now: datetime,
    ttl: timedelta,
) -> list[ManualTasks]:
    """Pick up to ``size`` manuals for a new session of ``worker_id``; locks as described above.

    Call inside the transaction that inserts the assignments, after :func:`lock_worker`.
    """
    candidates = rank_manuals(
        all_manuals(db),
        loads(db, now=now, ttl=ttl),
        target=target,
        exclude=seen_instructions(db, worker_id),
    )
    postgres = db.get_bind().dialect.name == "postgresql"
    chosen: list[ManualTasks] = []
    skipped: list[ManualTasks] = []

    def accept(batch: Sequence[ManualTasks]) -> None:
        ids = [i for m in batch for i in m.instruction_ids]
        fresh = loads(db, now=now, ttl=ttl, instruction_ids=ids)
        for m in batch:
            if len(chosen) < size and min(fresh.get(i, 0) for i in m.instruction_ids) < target:
                chosen.append(m)

    pos = 0
    while len(chosen) < size and pos < len(candidates):
        batch = candidates[pos : pos + size - len(chosen)]
        pos += len(batch)
        if not postgres:
            accept(batch)
            continue
        locked = set(_lock(db, [m.manual_id for m in batch], skip_locked=True))
        skipped.extend(m for m in batch if m.manual_id not in locked)
        accept([m for m in batch if m.manual_id in locked])
    if postgres and len(chosen) < size and skipped:
        _lock(db, [m.manual_id for m in skipped], skip_locked=False)
        accept(sorted(skipped, key=candidates.index))
    return chosen


def preview_manuals(db: Session, *, size: int) -> list[ManualTasks]:
    """What a preview shows: the first ``size`` manuals by need, without reserving anything."""
    ranked = rank_manuals(all_manuals(db), good_counts(db), target=2**31, exclude=set())
    return ranked[:size]
