"""Settings: environment prefix, defaults, and the production secret check."""

from __future__ import annotations

from pathlib import Path

import pytest
from pydantic import ValidationError

from app.core.settings import DEFAULT_DATABASE_URL, DEV_SECRET_KEY, Settings, get_settings


@pytest.fixture(autouse=True)
def _clean_env(monkeypatch: pytest.MonkeyPatch) -> None:
    for name in ("ENV", "DATABASE_URL", "DATA_DIR", "SECRET_KEY", "PORT", "HOST"):
        monkeypatch.delenv(f"ROBOBARISTA_{name}", raising=False)
    get_settings.cache_clear()


def test_defaults() -> None:
    s = Settings()
    assert s.database_url == DEFAULT_DATABASE_URL == "sqlite:///var/robobarista.sqlite3"
    assert s.data_dir == Path("var")
    assert s.blobs_dir == Path("var/blobs")
    assert s.checkpoints_dir == Path("var/checkpoints")
    assert s.env == "development"
    assert s.secret_key == DEV_SECRET_KEY


def test_environment_prefix(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("ROBOBARISTA_DATABASE_URL", "postgresql+psycopg://u@db:5432/rb")
    monkeypatch.setenv("ROBOBARISTA_DATA_DIR", str(tmp_path))
    monkeypatch.setenv("ROBOBARISTA_PORT", "9001")
    monkeypatch.setenv("DATABASE_URL", "sqlite:///ignored-without-prefix.sqlite3")
    s = get_settings()
    assert s.database_url == "postgresql+psycopg://u@db:5432/rb"
    assert s.data_dir == tmp_path
    assert s.port == 9001
    assert get_settings() is s  # read once


def test_production_refuses_the_development_secret(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ROBOBARISTA_ENV", "production")
    with pytest.raises(ValidationError, match="SECRET_KEY"):
        Settings()
    with pytest.raises(ValidationError, match="at least 32"):
        Settings(secret_key="short")
    ok = Settings(secret_key="x" * 40)
    assert ok.env == "production"


def test_bad_values_are_rejected(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ROBOBARISTA_PORT", "not-a-port")
    with pytest.raises(ValidationError, match="port"):
        Settings()
    with pytest.raises(ValidationError):
        Settings(env="staging")  # type: ignore[arg-type]
