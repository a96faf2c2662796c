"""Database rows -> an in-memory ``ml.dataset.Dataset`` (the "snapshot" step of DESIGN.md).

The learning side never touches SQL: ``robobarista features export`` and ``robobarista train``
without ``--dataset`` take a snapshot of the database here and hand the Dataset to
``ml.bundle.bundle_from_dataset``. The row mapping itself is the exporter's
(:func:`app.services.dataset_io.export_dataset`), so a snapshot and an exported dataset
directory hold exactly the same data.
"""

from __future__ import annotations

from sqlalchemy.orm import Session

from app.core.blobs import BlobStore
from app.core.db import make_engine, make_sessionmaker, session_scope
from app.core.migrate import upgrade
from app.core.settings import Settings
from app.services.dataset_io import export_dataset
from ml.dataset import Dataset


def snapshot(session: Session, blobs: BlobStore, *, name: str = "robobarista-snapshot") -> Dataset:
    """Every object, part, instruction and demonstration in the database, clouds from blobs."""
    return export_dataset(session, blobs, name=name)


def snapshot_from_settings(settings: Settings, *, name: str = "robobarista-snapshot") -> Dataset:
    """Migrate the configured database to head, then take a :func:`snapshot` of it."""
    upgrade(settings.database_url)
    engine = make_engine(settings.database_url)
    try:
        with session_scope(make_sessionmaker(engine)) as session:
            return snapshot(session, BlobStore(settings.blobs_dir), name=name)
    finally:
        engine.dispose()
