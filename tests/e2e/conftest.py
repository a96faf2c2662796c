"""Browser fixtures: Debian's Chromium driven by Playwright, a real uvicorn server on a real
database with a small task catalogue, and a screenshot folder.

Chromium is ``/usr/bin/chromium`` (``apt-get install chromium``; never ``playwright install``).
The editor bundle is ``webclient/dist`` (built by scripts/setup.sh) unless
``ROBOBARISTA_CROWD_WEBCLIENT_DIST`` points elsewhere. A missing browser or bundle fails the
browser tests under ``CI=true`` and skips them elsewhere, with the command that fixes it.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from tests.app.crowd_data import crowd_settings, load

REPO = Path(__file__).resolve().parents[2]
CHROMIUM = Path(os.environ.get("ROBOBARISTA_CHROMIUM", "/usr/bin/chromium"))
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking"]
SCREENSHOTS = REPO / "artifacts" / "screenshots"
IN_CI = os.environ.get("CI", "").lower() in {"1", "true", "yes"}


def _missing(message: str) -> None:
    if IN_CI:
        pytest.fail(message + " (CI=true: browser tests must run)")
    pytest.skip(message)


def editor_dist() -> Path:
    return Path(os.environ.get("ROBOBARISTA_CROWD_WEBCLIENT_DIST", REPO / "webclient" / "dist"))


@pytest.fixture(scope="session")
def browser() -> Iterator[Any]:
    """One headless Chromium for the whole run."""
    if not CHROMIUM.exists():
        _missing(f"{CHROMIUM} not found: apt-get update && apt-get install -y chromium")
    if not (editor_dist() / "index.html").is_file():
        _missing(f"no editor bundle at {editor_dist()}: run bash scripts/setup.sh")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=CHROMIUM_ARGS)
        try:
            yield b
        finally:
            b.close()


@pytest.fixture
def page(browser: Any) -> Iterator[Any]:
    """A fresh browser context (empty localStorage) and page, 1280 x 800."""
    context = browser.new_context(viewport={"width": 1280, "height": 800})
    pg = context.new_page()
    errors: list[str] = []
    pg.on("pageerror", lambda exc: errors.append(str(exc)))
    pg.errors = errors  # type: ignore[attr-defined]
    try:
        yield pg
    finally:
        context.close()


@pytest.fixture
def shot() -> Callable[[Any, str], Path]:
    """``shot(page, name)`` saves artifacts/screenshots/<name>.png and returns its path."""
    SCREENSHOTS.mkdir(parents=True, exist_ok=True)

    def take(pg: Any, name: str) -> Path:
        path = SCREENSHOTS / f"{name}.png"
        pg.screenshot(path=str(path))
        return path

    return take


@dataclass
class CrowdServer:
    url: str
    db: Any
    app: Any


@pytest.fixture
def crowd_server(db: Any, serve_app: Callable[[Any], str]) -> CrowdServer:
    """A real uvicorn serving the platform on ``db`` with a small generated dataset
    (ml.synthetic: three objects of one fold, expert and crowd demonstrations to seed from);
    sessions of one assignment."""
    from app.main import create_app
    from ml.synthetic import generate

    load(db, generate(3, seed=3, folds=1, scene_points=20_000, points_per_part=400))
    app = create_app(db.settings())
    app.state.crowd_settings = crowd_settings(
        crowd_session_size=1,
        crowd_target_per_task=5,
        crowd_webclient_dist=editor_dist(),
        prolific_completion_code="E2ECODE",
    )
    return CrowdServer(url=serve_app(app), db=db, app=app)
