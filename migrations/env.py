"""Alembic environment: URL from the application settings, batch mode for SQLite.

Called three ways: ``alembic`` on the command line (URL from ``ROBOBARISTA_DATABASE_URL``),
:func:`app.core.migrate.upgrade` (URL in ``config.attributes["database_url"]``, or an open
connection in ``config.attributes["connection"]``), and offline ``--sql`` mode.
"""

from __future__ import annotations

import importlib
import pkgutil
from logging.config import fileConfig
from typing import Any, Literal

from alembic import context
from sqlalchemy import Connection

import app
from app.core.db import make_engine
from app.core.settings import get_settings
from app.models import Base, UTCDateTime

config = context.config
if config.config_file_name is not None and not config.attributes.get("skip_logging"):
    fileConfig(config.config_file_name, disable_existing_loggers=False)

# Every table module shares app.models.Base; import them all (app/models.py, app/*_models.py)
# so that autogenerate sees every table.
for _module in pkgutil.iter_modules(app.__path__):
    if _module.name == "models" or _module.name.endswith("_models"):
        importlib.import_module(f"app.{_module.name}")
target_metadata = Base.metadata


def _url() -> str:
    url = config.attributes.get("database_url")
    return str(url) if url else get_settings().database_url


def _render_item(type_: str, obj: Any, autogen_context: Any) -> str | Literal[False]:
    """Render app.models.UTCDateTime as a plain DateTime so revisions never import app code."""
    if type_ == "type" and isinstance(obj, UTCDateTime):
        return "sa.DateTime(timezone=True)"
    return False


def _configure(connection: Connection) -> None:
    context.configure(
        connection=connection,
        target_metadata=target_metadata,
        render_as_batch=connection.dialect.name == "sqlite",
        compare_type=True,
        render_item=_render_item,
    )
    with context.begin_transaction():
        context.run_migrations()


def run_migrations_offline() -> None:
    context.configure(
        url=_url(),
        target_metadata=target_metadata,
        literal_binds=True,
        render_as_batch=_url().startswith("sqlite"),
    )
    with context.begin_transaction():
        context.run_migrations()


def run_migrations_online() -> None:
    connection = config.attributes.get("connection")
    if connection is not None:
        _configure(connection)
        return
    engine = make_engine(_url())
    try:
        with engine.connect() as conn:
            _configure(conn)
            conn.commit()
    finally:
        engine.dispose()


if context.is_offline_mode():
    run_migrations_offline()
else:
    run_migrations_online()
