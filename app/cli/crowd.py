"""Crowd commands: ``robobarista invite create`` makes an invite link for the worker flow.

An invite link (``/start?invite=CODE``) is the entry for a lab's own participants (DESIGN.md,
"Crowd marketplaces"); Prolific and MTurk links need no preparation. ``--max-sessions 1`` makes
a personal link (reopening it resumes the same session); a larger cap or none shares the link,
one session per browser.
"""

from __future__ import annotations

from datetime import timedelta
from typing import Annotated

import typer

from app.cli import cli
from app.core.db import make_engine, make_sessionmaker, session_scope
from app.core.migrate import upgrade
from app.core.settings import get_settings
from app.models import utcnow
from app.services.crowd_session import create_invite

invite_cli = typer.Typer(help="Invite links for the worker flow.", no_args_is_help=True)
cli.add_typer(invite_cli, name="invite")


@invite_cli.command("create")
def invite_create(
    label: Annotated[str, typer.Option(help="What the link is for (shown to admins).")] = "",
    max_sessions: Annotated[
        int | None,
        typer.Option(min=1, help="Sessions the link may open; 1 = personal. [default: no cap]"),
    ] = None,
    expires_days: Annotated[
        float | None, typer.Option(min=0.0, help="Days until the link stops working.")
    ] = None,
    base_url: Annotated[
        str, typer.Option(help="Public address of the service, for the printed link.")
    ] = "http://127.0.0.1:8000",
) -> None:
    """Create an invite and print its link: ``BASE_URL/start?invite=CODE``."""
    try:
        settings = get_settings()
    except ValueError as exc:
        typer.echo(f"configuration error: {exc}", err=True)
        raise typer.Exit(2) from None
    upgrade(settings.database_url)
    engine = make_engine(settings.database_url)
    try:
        with session_scope(make_sessionmaker(engine)) as session:
            expires = utcnow() + timedelta(days=expires_days) if expires_days else None
            invite = create_invite(
                session, label=label, max_sessions=max_sessions, expires_at=expires
            )
            code = invite.code
    finally:
        engine.dispose()
    typer.echo(f"{base_url.rstrip('/')}/start?invite={code}")
