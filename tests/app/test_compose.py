"""docker-compose.yml and the Dockerfile, checked without a Docker engine (none runs here)."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import pytest
import yaml
from sqlalchemy.engine import make_url

from app.core.settings import Settings

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def compose() -> dict[str, Any]:
    data = yaml.safe_load((ROOT / "docker-compose.yml").read_text())
    assert isinstance(data, dict)
    return data


def _env(service: dict[str, Any]) -> dict[str, str]:
    env = service.get("environment", {})
    if isinstance(env, list):
        env = dict(item.split("=", 1) for item in env)
    return {k: str(v) for k, v in env.items()}


def _substitute(value: str) -> str:
    """Compose interpolation with defaults: ${X:-d} -> d, ${X:?msg} -> a set value."""
    value = re.sub(r"\$\{(\w+):-([^}]*)\}", r"\2", value)
    return re.sub(r"\$\{(\w+):\?[^}]*\}", "x" * 40, value)


def test_every_service_can_start(compose: dict[str, Any]) -> None:
    services = compose["services"]
    assert {"db", "api"} <= set(services)
    for name, service in services.items():
        assert "image" in service or "build" in service, f"{name} has neither image nor build"
        for dep in service.get("depends_on", {}):
            assert dep in services, f"{name} depends on unknown service {dep}"
        for volume in service.get("volumes", []):
            source = str(volume).split(":", 1)[0]
            if not source.startswith((".", "/")):
                assert source in (compose.get("volumes") or {}), f"volume {source} not declared"


def test_database_has_a_healthcheck(compose: dict[str, Any]) -> None:
    db = compose["services"]["db"]
    assert db["image"].startswith("postgres:")
    test = " ".join(db["healthcheck"]["test"])
    assert "pg_isready" in test
    env = _env(db)
    assert {"POSTGRES_USER", "POSTGRES_PASSWORD", "POSTGRES_DB"} <= set(env)


def test_api_waits_for_a_healthy_database_migrates_and_serves(compose: dict[str, Any]) -> None:
    api = compose["services"]["api"]
    assert api["depends_on"]["db"]["condition"] == "service_healthy"
    assert (ROOT / api["build"]["context"] / api["build"]["dockerfile"]).is_file()
    command = " ".join(api["command"]) if isinstance(api["command"], list) else api["command"]
    assert command.index("robobarista db upgrade") < command.index("robobarista serve")
    assert "--host 0.0.0.0" in command and "--port 8000" in command
    assert any(str(p).endswith(":8000") for p in api["ports"])
    assert "/healthz" in " ".join(api["healthcheck"]["test"])


def test_api_environment_makes_valid_settings(compose: dict[str, Any]) -> None:
    services = compose["services"]
    env = {k: _substitute(v) for k, v in _env(services["api"]).items()}
    settings = Settings(
        **{
            k.removeprefix("ROBOBARISTA_").lower(): v
            for k, v in env.items()
            if k.removeprefix("ROBOBARISTA_").lower() in Settings.model_fields
        }
    )
    assert settings.env == "production"  # so the secret check is on, and passes
    url = make_url(settings.database_url)
    assert url.drivername == "postgresql+psycopg"
    assert url.host == "db" and url.host in services
    db_env = _env(services["db"])
    assert url.username == db_env["POSTGRES_USER"]
    assert url.database == db_env["POSTGRES_DB"]
    assert _substitute(db_env["POSTGRES_PASSWORD"]) == url.password
    assert "${ROBOBARISTA_SECRET_KEY:?" in _env(services["api"])["ROBOBARISTA_SECRET_KEY"]


def test_dockerfile_installs_cpu_torch_first_and_serves() -> None:
    text = (ROOT / "Dockerfile").read_text()
    lines = [line.strip() for line in text.splitlines() if line.strip().startswith("RUN")]
    torch = next(i for i, line in enumerate(lines) if "torch==" in line)
    project = next(i for i, line in enumerate(lines) if "pip install -e ." in line)
    assert torch < project
    assert "ARG TORCH_VERSION=2.13.0" in text
    assert "download.pytorch.org/whl/cpu" in text
    assert "npm run build" in text and "webclient/dist" in text
    cmd = next(line for line in text.splitlines() if line.startswith("CMD"))
    assert "robobarista db upgrade" in cmd and "robobarista serve" in cmd
    for copied in re.findall(r"^COPY (?!--from)(\S+)", text, flags=re.M):
        assert (ROOT / copied.rstrip("/")).exists(), f"Dockerfile copies missing {copied}"
