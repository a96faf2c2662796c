"""Data and service commands: ``serve``, ``db upgrade``, ``demo``, ``import``, ``export``.

Bad input exits with status 2 and one line ``FILE:LINE: message`` on stderr; an import either
loads everything or nothing (app/services/dataset_io.py).
"""

from __future__ import annotations

import os
import time
from collections.abc import Iterator
from contextlib import contextmanager
from enum import StrEnum
from pathlib import Path
from typing import Annotated, NoReturn

import typer
from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TaskID,
    TextColumn,
    TimeElapsedColumn,
)
from sqlalchemy import func, select
from sqlalchemy.engine import make_url
from sqlalchemy.exc import OperationalError

from app.cli import cli, db_cli
from app.core.blobs import BlobStore
from app.core.db import make_engine, make_sessionmaker, session_scope
from app.core.migrate import current_revision, upgrade
from app.core.settings import Settings, get_settings
from app.models import Object
from app.services.dataset_io import ImportSummary, export_dataset, import_all_or_nothing
from ml.dataset import Dataset, DatasetError

err = Console(stderr=True)

EXIT_BAD_INPUT = 2
EXIT_UNAVAILABLE = 1


class ImportFormat(StrEnum):
    auto = "auto"
    native = "native"
    robobarista = "robobarista"


class ExportFormat(StrEnum):
    native = "native"


def _fail(message: str) -> NoReturn:
    typer.echo(message, err=True)  # plain text, never wrapped: FILE:LINE stays greppable
    raise typer.Exit(EXIT_BAD_INPUT)


def _settings() -> Settings:
    try:
        return get_settings()
    except ValueError as exc:
        _fail(f"configuration error: {exc}")


def _migrate(settings: Settings, revision: str = "head") -> None:
    """``alembic upgrade`` with a one-line message (exit 1) when the database is unreachable."""
    try:
        upgrade(settings.database_url, revision)
    except OperationalError as exc:
        typer.echo(f"cannot reach the database {_safe_url(settings)}: {exc.orig}", err=True)
        raise typer.Exit(EXIT_UNAVAILABLE) from None


def _safe_url(settings: Settings) -> str:
    return make_url(settings.database_url).render_as_string(hide_password=True)


@contextmanager
def _progress() -> Iterator[Progress]:
    with Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        console=err,
        transient=False,
    ) as bar:
        yield bar


def _import(settings: Settings, ds: Dataset, root: Path | None) -> ImportSummary:
    engine = make_engine(settings.database_url, echo=settings.db_echo)
    try:
        with _progress() as bar:
            tasks: dict[str, TaskID] = {}

            def report(stage: str, done: int, total: int) -> None:
                label = {"clouds": "storing clouds", "rows": "inserting rows"}.get(stage, stage)
                if stage not in tasks:
                    tasks[stage] = bar.add_task(label, total=total)
                bar.update(tasks[stage], completed=done, total=total)

            try:
                return import_all_or_nothing(
                    make_sessionmaker(engine), ds, BlobStore(settings.blobs_dir), progress=report
                )
            except DatasetError as exc:
                bar.stop()
                shown = exc.located(root) if root is not None else str(exc)
                _fail(f"{shown}\nnothing was imported")
    finally:
        engine.dispose()


def _print_summary(summary: ImportSummary, seconds: float) -> None:
    typer.echo(
        f"imported {summary.objects} objects, {summary.parts} parts, {summary.manuals} manuals, "
        f"{summary.instructions} instructions, {summary.demonstrations} demonstrations "
        f"({summary.workers} new workers, {summary.blobs_created} new blobs) in {seconds:.1f} s"
    )


def _object_count(settings: Settings) -> int:
    engine = make_engine(settings.database_url)
    try:
        with session_scope(make_sessionmaker(engine)) as session:
            return session.scalar(select(func.count(Object.id))) or 0
    finally:
        engine.dispose()


@db_cli.command("upgrade")
def db_upgrade(
    revision: Annotated[str, typer.Option(help="Target Alembic revision.")] = "head",
) -> None:
    """Migrate the database (ROBOBARISTA_DATABASE_URL) to the newest schema (Alembic)."""
    settings = _settings()
    _migrate(settings, revision)
    engine = make_engine(settings.database_url)
    try:
        typer.echo(f"database at revision {current_revision(engine)}")
    finally:
        engine.dispose()


@db_cli.command("current")
def db_current() -> None:
    """Print the Alembic revision the database is at ("none" before the first upgrade)."""
    engine = make_engine(_settings().database_url)
    try:
        typer.echo(current_revision(engine) or "none")
    finally:
        engine.dispose()


@cli.command()
def serve(
    host: Annotated[
        str | None, typer.Option(help="Interface to bind [default: 127.0.0.1].")
    ] = None,
    port: Annotated[int | None, typer.Option(help="Port to listen on [default: 8000].")] = None,
) -> None:
    """Serve the API and the editor with uvicorn; migrates the database at start-up."""
    import uvicorn

    from app.main import create_app

    settings = _settings()
    uvicorn.run(
        create_app(settings),
        host=host or settings.host,
        port=port or settings.port,
        log_level=settings.log_level,
        proxy_headers=True,
    )


@cli.command()
def demo(
    objects: Annotated[int, typer.Option(min=1, help="Number of synthetic objects.")] = 40,
    seed: Annotated[int, typer.Option(help="Random seed (same seed, same dataset).")] = 0,
    if_empty: Annotated[
        bool, typer.Option("--if-empty", help="Do nothing when the database already has objects.")
    ] = False,
) -> None:
    """Generate a synthetic dataset (ml.synthetic) and import it, all or nothing.

    The generator builds objects from a body and parts (knobs, levers, nozzles...), manuals with
    synonyms, expert trajectories and noisy crowd demonstrations (docs/synthetic.md).
    """
    settings = _settings()
    _migrate(settings)
    if if_empty:
        count = _object_count(settings)
        if count:
            typer.echo(f"database already has {count} objects; nothing to do")
            return
    from ml.synthetic import generate

    start = time.perf_counter()
    with err.status(f"generating {objects} synthetic objects (seed {seed})"):
        ds = generate(objects, seed=seed)
    generated = time.perf_counter() - start
    typer.echo(f"generated {len(ds.objects)} objects in {generated:.1f} s", err=True)
    summary = _import(settings, ds, None)
    _print_summary(summary, time.perf_counter() - start)


@cli.command("import")
def import_(
    directory: Annotated[
        Path, typer.Argument(help="Dataset directory (format v1 or the original layout).")
    ],
    format: Annotated[
        ImportFormat,
        typer.Option(
            "--format",
            help="auto: the original Robobarista layout when folds.json exists, else native v1.",
        ),
    ] = ImportFormat.auto,
) -> None:
    """Import a dataset directory into the database, all or nothing.

    Any problem (missing file, malformed JSON/YAML, NaN, zero quaternion, unknown part, a path
    leaving the directory...) prints FILE:LINE: message, exits with status 2 and imports nothing.
    """
    from ml.dataset import read_dataset

    settings = _settings()
    _migrate(settings)
    start = time.perf_counter()
    try:
        with err.status(f"reading {directory}"):
            ds = read_dataset(directory, format=format.value)
    except DatasetError as exc:
        _fail(f"{exc.located(directory)}\nnothing was imported")
    summary = _import(settings, ds, directory)
    _print_summary(summary, time.perf_counter() - start)


@cli.command()
def export(
    directory: Annotated[Path, typer.Argument(help="Where to write (absent or empty).")],
    format: Annotated[
        ExportFormat, typer.Option("--format", help="native: dataset directory format v1.")
    ] = ExportFormat.native,
    name: Annotated[str, typer.Option(help="Dataset name in dataset.json.")] = "robobarista-export",
    overwrite: Annotated[
        bool, typer.Option("--overwrite", help="Replace a dataset already in DIRECTORY.")
    ] = False,
) -> None:
    """Export the whole database as a dataset directory (docs/dataset-format.md)."""
    from ml.dataset import write_dataset

    settings = _settings()
    _migrate(settings)
    engine = make_engine(settings.database_url)
    start = time.perf_counter()
    try:
        with session_scope(make_sessionmaker(engine)) as session:
            ds = export_dataset(session, BlobStore(settings.blobs_dir), name=name)
    finally:
        engine.dispose()
    if directory.exists() and not directory.is_dir():
        _fail(f"{directory}: exists and is not a directory")
    if directory.is_dir() and any(directory.iterdir()) and not overwrite:
        _fail(f"{directory}: not empty (pass --overwrite to replace a dataset there)")
    try:
        write_dataset(ds, directory, overwrite=overwrite)
    except DatasetError as exc:
        _fail(f"{exc}")
    typer.echo(
        f"exported {len(ds.objects)} objects, {len(ds.parts)} parts, "
        f"{len(ds.instructions)} instructions, {len(ds.demonstrations)} demonstrations "
        f"to {os.fspath(directory)} in {time.perf_counter() - start:.1f} s"
    )
