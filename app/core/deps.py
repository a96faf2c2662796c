"""FastAPI dependencies for what routes need: settings, the blob store, a DB session.

Everything comes from ``app.state`` (set by :func:`app.main.create_app`), so two apps with two
configurations can live in one process (tests do this).
"""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request

from app.core.blobs import BlobStore
from app.core.db import SessionDep
from app.core.settings import Settings


def get_app_settings(request: Request) -> Settings:
    settings: Settings = request.app.state.settings
    return settings


def get_blobs(request: Request) -> BlobStore:
    blobs: BlobStore = request.app.state.blobs
    return blobs


SettingsDep = Annotated[Settings, Depends(get_app_settings)]
BlobsDep = Annotated[BlobStore, Depends(get_blobs)]

__all__ = ["BlobsDep", "SessionDep", "SettingsDep"]
