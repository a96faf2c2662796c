"""The ``robobarista`` command line (Typer). ``robobarista --help`` lists every command.

Command modules register their commands on :data:`cli` (or a sub-app such as :data:`db_cli`)
when imported; the import lines at the bottom are the list of modules (one line each).
Global options ``--database-url`` / ``--data-dir`` override ``ROBOBARISTA_DATABASE_URL`` /
``ROBOBARISTA_DATA_DIR`` for the command that follows.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated

import typer

from app.core.settings import get_settings

cli = typer.Typer(
    name="robobarista",
    help="Robobarista: crowd-sourced manipulation demonstrations and the multimodal embedding.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode="markdown",
)
db_cli = typer.Typer(
    help="Database maintenance (Alembic migrations).",
    no_args_is_help=True,
    rich_markup_mode="markdown",
)
cli.add_typer(db_cli, name="db")


@cli.callback()
def _global_options(
    database_url: Annotated[
        str | None,
        typer.Option(
            "--database-url",
            help="SQLAlchemy URL (overrides ROBOBARISTA_DATABASE_URL), "
            "e.g. sqlite:///var/robobarista.sqlite3 or postgresql+psycopg://u@host/db.",
            show_default=False,
        ),
    ] = None,
    data_dir: Annotated[
        Path | None,
        typer.Option(
            "--data-dir",
            help="Blob and checkpoint directory (overrides ROBOBARISTA_DATA_DIR).",
            show_default=False,
        ),
    ] = None,
) -> None:
    """Robobarista: crowd-sourced manipulation demonstrations and the multimodal embedding."""
    if database_url is not None:
        os.environ["ROBOBARISTA_DATABASE_URL"] = database_url
    if data_dir is not None:
        os.environ["ROBOBARISTA_DATA_DIR"] = str(data_dir)
    get_settings.cache_clear()


def main() -> None:
    """Entry point of the ``robobarista`` script (pyproject ``[project.scripts]``)."""
    cli()


# Command modules (each registers its commands on `cli` when imported): one plain
# `import app.cli.<module>` line each (noqa E402, F401), a form import sorting keeps apart.
import app.cli.crowd  # noqa: E402, F401
import app.cli.data  # noqa: E402, F401
import app.cli.evaluate  # noqa: E402, F401
import app.cli.ml  # noqa: E402, F401
