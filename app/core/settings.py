"""Service configuration from the environment (prefix ``ROBOBARISTA_``).

One :class:`Settings` class, read once through :func:`get_settings`; code that needs another
configuration (tests, the CLI with ``--database-url``) builds its own ``Settings(...)`` and passes
it down explicitly (``create_app(settings)``), so nothing depends on import-time globals.

Relative paths (the default SQLite file ``var/robobarista.sqlite3``, ``DATA_DIR`` ``var/``) are
relative to the working directory of the process.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Literal

from pydantic import Field, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

#: The development secret. Accepted only outside production (see ``Settings._refuse_dev_secret``).
DEV_SECRET_KEY = "dev-insecure-secret-change-me"
DEFAULT_DATABASE_URL = "sqlite:///var/robobarista.sqlite3"


class Settings(BaseSettings):
    """Every configuration variable of the service; environment names are ``ROBOBARISTA_<NAME>``."""

    model_config = SettingsConfigDict(
        env_prefix="ROBOBARISTA_", env_file=None, extra="ignore", frozen=True
    )

    env: Literal["development", "test", "production"] = Field(
        default="development",
        description="Deployment mode; `production` demands a real SECRET_KEY.",
    )
    database_url: str = Field(
        default=DEFAULT_DATABASE_URL,
        description="SQLAlchemy URL: sqlite:///PATH (WAL, foreign keys on) or "
        "postgresql+psycopg://user:pw@host:5432/db.",
    )
    data_dir: Path = Field(
        default=Path("var"), description="Blobs (content-addressed clouds, meshes) and checkpoints."
    )
    secret_key: str = Field(
        default=DEV_SECRET_KEY, description="Signs session material; must be set in production."
    )
    host: str = Field(default="127.0.0.1", description="Interface `robobarista serve` binds to.")
    port: int = Field(
        default=8000, ge=1, le=65535, description="Port `robobarista serve` listens on."
    )
    log_level: Literal["critical", "error", "warning", "info", "debug"] = Field(
        default="info", description="Log level of the service and uvicorn."
    )
    db_echo: bool = Field(default=False, description="Log every SQL statement (debugging).")
    migrate_on_startup: bool = Field(
        default=True, description="Run `alembic upgrade head` when the web app starts."
    )

    @model_validator(mode="after")
    def _refuse_dev_secret(self) -> Settings:
        if self.env == "production" and (
            self.secret_key == DEV_SECRET_KEY or len(self.secret_key) < 32
        ):
            raise ValueError(
                "ROBOBARISTA_SECRET_KEY must be set to a random value of at least 32 characters "
                "when ROBOBARISTA_ENV=production (e.g. `python -c 'import secrets; "
                "print(secrets.token_urlsafe(48))'`)"
            )
        return self

    @property
    def blobs_dir(self) -> Path:
        """Content-addressed blob files: ``DATA_DIR/blobs/ab/cdef...``."""
        return self.data_dir / "blobs"

    @property
    def checkpoints_dir(self) -> Path:
        """Published model checkpoints: ``DATA_DIR/checkpoints``."""
        return self.data_dir / "checkpoints"


@lru_cache(maxsize=1)
def get_settings() -> Settings:
    """The process-wide settings read from the environment (cached; tests build their own)."""
    return Settings()
