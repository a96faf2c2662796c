"""Workers starting at the same moment get consistent assignments, never double-booked.

Each worker runs ``start_session`` in its own thread with its own database session, released
together by a barrier, against the real database (PostgreSQL row locks with SKIP LOCKED and the
blocking second pass; SQLite's write lock). Capacity is tight, so any double-booking shows up as
a task handed out beyond its target."""

from __future__ import annotations

import threading
from collections import Counter
from typing import Any

import pytest
from sqlalchemy import select

from app.crowd_settings import CrowdSettings
from app.models import Assignment, CrowdSession
from app.services.crowd_errors import NoWork
from app.services.crowd_session import start_session
from app.services.marketplace import Entry
from tests.app.crowd_data import load, tasks_dataset


def _race(db: Any, n_workers: int, cfg: CrowdSettings) -> dict[str, list[int] | str]:
    barrier = threading.Barrier(n_workers)
    out: dict[str, list[int] | str] = {}

    def work(k: int) -> None:
        entry = Entry(platform="prolific", worker_id=f"w{k}", study="st", attempt=f"s{k}")
        session = db.sessionmaker()
        try:
            barrier.wait(timeout=30)
            started = start_session(session, entry, secret_key="k" * 32, cfg=cfg)
            out[f"w{k}"] = [a.manual_id for a in started.session.assignments]
        except NoWork:
            out[f"w{k}"] = "no work"
        except Exception as exc:  # surfaced by the assertion below
            out[f"w{k}"] = f"error: {exc!r}"
        finally:
            session.close()

    threads = [threading.Thread(target=work, args=(k,)) for k in range(n_workers)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=60)
    return out


def _per_manual(db: Any) -> Counter[int]:
    with db.session() as s:
        rows = s.execute(
            select(Assignment.manual_id)
            .join(CrowdSession, CrowdSession.id == Assignment.session_id)
            .where(CrowdSession.preview.is_(False))
        ).all()
    return Counter(m for (m,) in rows)


@pytest.mark.timeout(120)
def test_tight_capacity_gives_disjoint_sessions(db: Any) -> None:
    load(db, tasks_dataset([0] * 6))
    cfg = CrowdSettings.model_validate({"crowd_session_size": 2, "crowd_target_per_task": 1})
    out = _race(db, 5, cfg)
    assert not [v for v in out.values() if isinstance(v, str) and v.startswith("error")], out
    served = [v for v in out.values() if isinstance(v, list)]
    # six manuals, target one each, two per session: exactly three workers get work
    assert len(served) == 3 and all(len(v) == 2 for v in served), out
    assert sorted(m for v in served for m in v) == sorted(set(m for v in served for m in v))
    assert max(_per_manual(db).values()) == 1
    assert sum(1 for v in out.values() if v == "no work") == 2


@pytest.mark.timeout(120)
def test_shared_capacity_is_never_exceeded(db: Any) -> None:
    # two manuals that each take two more demonstrations; four workers want both at once
    load(db, tasks_dataset([0, 0]))
    cfg = CrowdSettings.model_validate({"crowd_session_size": 2, "crowd_target_per_task": 2})
    out = _race(db, 4, cfg)
    assert not [v for v in out.values() if isinstance(v, str) and v.startswith("error")], out
    per_manual = _per_manual(db)
    assert sorted(per_manual.values()) == [2, 2], (out, per_manual)
    assert sum(len(v) for v in out.values() if isinstance(v, list)) == 4
