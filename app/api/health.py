"""``GET /healthz``: the service answers and its database is reachable and migrated."""

from __future__ import annotations

from alembic.runtime.migration import MigrationContext
from fastapi import APIRouter
from sqlalchemy import text
from sqlalchemy.exc import SQLAlchemyError

from app.api.errors import Problem
from app.core.db import SessionDep
from app.core.migrate import head_revision
from app.schemas import Health

router = APIRouter(tags=["health"])


@router.get("/healthz", response_model=Health, summary="Liveness and database check")
def healthz(session: SessionDep) -> Health:
    """200 when ``SELECT 1`` succeeds and the schema is at the newest migration, else 503."""
    try:
        session.execute(text("SELECT 1"))
        revision = MigrationContext.configure(session.connection()).get_current_revision()
    except SQLAlchemyError as exc:
        raise Problem(503, f"The database does not answer: {type(exc).__name__}.") from exc
    head = head_revision()
    if revision != head:
        raise Problem(
            503,
            f"The database is at migration {revision!r}, the code expects {head!r}; "
            "run `robobarista db upgrade`.",
        )
    return Health(status="ok", database=session.get_bind().dialect.name, revision=revision)
