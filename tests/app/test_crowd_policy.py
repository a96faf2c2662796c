"""The assignment policy (app/services/assignment.py): fewest good demonstrations first, never
the same instruction twice for a worker, a target per task counting reservations; on SQLite and
PostgreSQL."""

from __future__ import annotations

from typing import Any

from sqlalchemy import select

from app.models import Assignment, CrowdSession, Manual
from app.services.assignment import ManualTasks, rank_manuals
from tests.app.crowd_data import crowd_client, load, prolific, tasks_dataset


def test_rank_is_fewest_first_and_respects_exclusions_and_target() -> None:
    m = [
        ManualTasks(1, 1, (10, 11)),
        ManualTasks(2, 2, (20, 21)),
        ManualTasks(3, 3, (30,)),
        ManualTasks(4, 4, (40, 41)),
    ]
    load = {10: 2, 11: 2, 20: 0, 21: 5, 30: 1, 40: 3, 41: 3}
    ranked = rank_manuals(m, load, target=3, exclude=set())
    # manual 2 (min 0) before 3 (min 1) before 1 (min 2); manual 4 is at the target everywhere
    assert [x.manual_id for x in ranked] == [2, 3, 1]
    assert [x.manual_id for x in rank_manuals(m, load, target=3, exclude={21})] == [3, 1]
    # ties on the minimum fall back to the mean load, then the id
    tie = rank_manuals(
        [ManualTasks(5, 5, (50, 51)), ManualTasks(6, 6, (60, 61))],
        {50: 0, 51: 4, 60: 0, 61: 1},
        target=9,
        exclude=set(),
    )
    assert [x.manual_id for x in tie] == [6, 5]


def _session_manuals(db: Any, token_index: int) -> list[str]:
    with db.session() as s:
        sessions = s.scalars(select(CrowdSession).order_by(CrowdSession.id)).all()
        row = sessions[token_index]
        return [
            s.get(Manual, a.manual_id).key  # type: ignore[union-attr]
            for a in sorted(row.assignments, key=lambda a: a.index)
        ]


def test_fewest_good_first(db: Any) -> None:
    # obj0 has 2 good crowd demos on each step; obj1 one; obj2 none but a rejected and a
    # flagged one (neither counts) and an expert one (does not count for the crowd target).
    demos = {
        (0, 1): [("crowd", "accepted"), ("crowd", "pending")],
        (0, 2): [("crowd", "accepted"), ("crowd", "pending")],
        (1, 1): [("crowd", "pending")],
        (1, 2): [("crowd", "accepted")],
        (2, 1): [("crowd", "rejected"), ("crowd", "flagged"), ("expert", "accepted")],
    }
    load(db, tasks_dataset([0, 0, 0], demos=demos))
    with crowd_client(db, crowd_session_size=3, crowd_target_per_task=5) as c:
        prolific(c, "w1")
    assert _session_manuals(db, 0) == ["obj2/m", "obj1/m", "obj0/m"]


def test_never_the_same_instruction_twice(db: Any) -> None:
    load(db, tasks_dataset([0, 0, 0, 0]))
    with crowd_client(db, crowd_session_size=2, crowd_target_per_task=10) as c:
        prolific(c, "w1", session="first")
        prolific(c, "w1", session="second")  # a second attempt of the same worker
        third = c.get(
            "/start",
            params={"PROLIFIC_PID": "w1", "STUDY_ID": "STUDY", "SESSION_ID": "third"},
            follow_redirects=False,
        )
    first, second = _session_manuals(db, 0), _session_manuals(db, 1)
    assert len(first) == len(second) == 2
    assert not set(first) & set(second)
    # all four manuals are used up for w1: no work, a clear page, no empty session
    assert third.status_code == 503 and "no tasks left for you" in third.text
    assert db.count(CrowdSession) == 2


def test_target_counts_reservations(db: Any) -> None:
    load(db, tasks_dataset([0, 0, 0]))
    with crowd_client(db, crowd_session_size=3, crowd_target_per_task=1) as c:
        prolific(c, "w1")  # reserves all three manuals
        r = c.get(
            "/start",
            params={"PROLIFIC_PID": "w2", "STUDY_ID": "STUDY", "SESSION_ID": "S"},
            follow_redirects=False,
        )
    assert r.status_code == 503
    assert len(_session_manuals(db, 0)) == 3
    assert db.count(Assignment) == 3


def test_expired_and_preview_sessions_do_not_reserve(db: Any) -> None:
    from datetime import timedelta

    from app.models import utcnow

    load(db, tasks_dataset([0, 0]))
    with crowd_client(db, crowd_session_size=2, crowd_target_per_task=1) as c:
        r = c.get(
            "/start",
            params={"assignmentId": "ASSIGNMENT_ID_NOT_AVAILABLE", "hitId": "H"},
            follow_redirects=False,
        )
        assert r.status_code == 303
        prolific(c, "w1")  # the preview reserved nothing
        with db.session() as s:
            for row in s.scalars(select(CrowdSession).where(CrowdSession.preview.is_(False))):
                row.created_at = utcnow() - timedelta(hours=25)
        prolific(c, "w2")  # w1's session is past the 24 h TTL: its tasks are free again
    assert db.count(CrowdSession) == 3
    assert _session_manuals(db, 1) == _session_manuals(db, 2) == ["obj0/m", "obj1/m"]
