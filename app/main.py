"""The web application: ``create_app(settings)`` wires settings, database, blobs and routers.

Start-up (the lifespan) migrates the database to ``head`` with Alembic (never ``create_all``)
unless ``migrate_on_startup`` is off. The engine, session factory, settings and blob store live on
``app.state``; dependencies in app/core/deps.py read them from there.
"""

from __future__ import annotations

import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import FastAPI
from fastapi.middleware.gzip import GZipMiddleware
from starlette.concurrency import run_in_threadpool

from app.api import assets, crowd, health, objects, pages
from app.api.errors import install_error_handlers
from app.core.blobs import BlobStore
from app.core.db import make_engine, make_sessionmaker
from app.core.migrate import upgrade
from app.core.settings import Settings, get_settings

logger = logging.getLogger("app")


def create_app(settings: Settings | None = None) -> FastAPI:
    """A configured FastAPI app; ``settings`` defaults to the environment's."""
    settings = settings or get_settings()
    engine = make_engine(settings.database_url, echo=settings.db_echo)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        if settings.migrate_on_startup:
            await run_in_threadpool(upgrade, settings.database_url)
        settings.blobs_dir.mkdir(parents=True, exist_ok=True)
        try:
            yield
        finally:
            engine.dispose()

    app = FastAPI(
        title="Robobarista",
        version="0.1.0",
        summary="Crowd-sourced manipulation demonstrations and the multimodal embedding.",
        lifespan=lifespan,
    )
    app.state.settings = settings
    app.state.engine = engine
    app.state.sessionmaker = make_sessionmaker(engine)
    app.state.blobs = BlobStore(settings.blobs_dir)

    install_error_handlers(app)
    app.add_middleware(GZipMiddleware, minimum_size=1024)
    app.include_router(health.router)
    app.include_router(objects.router)
    app.include_router(assets.router)
    app.include_router(crowd.router)
    app.include_router(pages.router)
    return app
