"""Catalogue API: health, objects, instructions; every error is problem+json, never 500."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pytest

from app.core.db import SessionDep  # module level: FastAPI resolves the annotation here
from tests.conftest import TestDatabase

PROBLEM = "application/problem+json"


def _problem(response: Any, status: int) -> dict[str, Any]:
    assert response.status_code == status, response.text
    assert response.headers["content-type"] == PROBLEM
    body: dict[str, Any] = response.json()
    assert body["status"] == status
    assert body["title"] and body["type"].startswith("https://")
    assert isinstance(body["detail"], str) and len(body["detail"]) > 10
    return body


def test_healthz(client: Any, db: TestDatabase) -> None:
    r = client.get("/healthz")
    assert r.status_code == 200
    body = r.json()
    assert body["status"] == "ok"
    assert body["database"] == db.backend
    assert body["revision"]


def test_openapi_lists_the_routes(client: Any) -> None:
    paths = client.get("/openapi.json").json()["paths"]
    for path in (
        "/healthz",
        "/api/v1/objects",
        "/api/v1/objects/{object_id}",
        "/api/v1/instructions/{instruction_id}",
        "/api/v1/objects/{object_id}/cloud",
        "/api/v1/parts/{part_id}/cloud",
        "/api/v1/parts/{part_id}/mesh",
    ):
        assert path in paths


def test_objects_list_and_detail(client: Any, seed_db: Callable[..., Any]) -> None:
    ds = seed_db()
    page = client.get("/api/v1/objects").json()
    assert page["total"] == len(ds.objects) == 2
    first = page["items"][0]
    assert first["key"] == "obj000"
    assert first["part_count"] == 2 and first["instruction_count"] == 2
    assert first["point_count"] == 100
    assert first["cloud_url"] == f"/api/v1/objects/{first['id']}/cloud"

    detail = client.get(f"/api/v1/objects/{first['id']}").json()
    assert detail["meta"] == {"brand": "acme"}
    knob = detail["parts"][0]
    assert knob["key"] == "obj000/p0" and knob["label"] == "knob"
    assert knob["frame"] == {"origin": [0.0, 0.05, 0.3], "q": [0.0, 0.0, 0.0, 1.0]}
    assert knob["articulation"]["type"] == "revolute"
    assert knob["mesh_url"] == f"/api/v1/parts/{knob['id']}/mesh"
    assert detail["parts"][1]["mesh_url"] is None
    (manual,) = detail["manuals"]
    assert manual["title"] == "Make an espresso"
    assert [i["step"] for i in manual["instructions"]] == [1, 2]
    assert manual["instructions"][0]["part_id"] == knob["id"]


def test_objects_filters_and_paging(
    client: Any, seed_db: Callable[..., Any], make_dataset: Any
) -> None:
    seed_db(make_dataset(n_objects=6))
    page = client.get("/api/v1/objects", params={"limit": 2, "offset": 1}).json()
    assert [o["key"] for o in page["items"]] == ["obj001", "obj002"]
    assert page["total"] == 6
    by_fold = client.get("/api/v1/objects", params={"fold": 0}).json()
    assert [o["key"] for o in by_fold["items"]] == ["obj000", "obj005"]
    none = client.get("/api/v1/objects", params={"category": "toaster"}).json()
    assert none == {"items": [], "total": 0, "limit": 100, "offset": 0}


def test_instruction_detail(client: Any, seed_db: Callable[..., Any]) -> None:
    seed_db()
    obj = client.get("/api/v1/objects").json()["items"][1]
    ins_id = client.get(f"/api/v1/objects/{obj['id']}").json()["manuals"][0]["instructions"][1][
        "id"
    ]
    body = client.get(f"/api/v1/instructions/{ins_id}").json()
    assert body["key"] == "obj001/m1/s2"
    assert body["text"] == "Turn part 1"
    assert body["object"]["key"] == "obj001"
    assert body["manual"]["title"] == "Make an espresso"
    assert body["part"]["key"] == "obj001/p1"
    assert body["demonstration_count"] == 2


@pytest.mark.parametrize(
    "path",
    [
        "/api/v1/objects/999",
        "/api/v1/objects/0",
        "/api/v1/objects/-3",
        "/api/v1/objects/abc",
        "/api/v1/objects/99999999999999999999",
        "/api/v1/instructions/42",
        "/api/v1/instructions/1.5",
        "/api/v1/parts/7/cloud",
        "/api/v1/objects/8/cloud",
        "/api/v1/parts/x/mesh",
        "/api/v1/nothing-here",
    ],
)
def test_bad_ids_are_404_problems(client: Any, path: str) -> None:
    body = _problem(client.get(path), 404)
    assert "500" not in body["detail"]


@pytest.mark.parametrize(
    ("params", "field"),
    [
        ({"limit": 0}, "limit"),
        ({"limit": 5000}, "limit"),
        ({"limit": "ten"}, "limit"),
        ({"offset": -1}, "offset"),
        ({"fold": "first"}, "fold"),
        ({"category": "x" * 101}, "category"),
    ],
)
def test_bad_query_is_a_readable_422(client: Any, params: dict[str, Any], field: str) -> None:
    body = _problem(client.get("/api/v1/objects", params=params), 422)
    assert f"query parameter '{field}'" in body["detail"]
    assert body["errors"][0]["field"] == field


def test_wrong_method_is_405_problem(client: Any) -> None:
    body = _problem(client.post("/api/v1/objects"), 405)
    assert "POST" in body["detail"]


def test_unexpected_errors_become_logged_500_problems(settings: Any) -> None:
    """The catch-all exists (routes never reach it: every other test here proves that)."""
    from fastapi.testclient import TestClient

    from app.main import create_app

    app = create_app(settings)

    @app.get("/boom")
    def boom() -> None:
        raise RuntimeError("kaput")

    with TestClient(app, raise_server_exceptions=False) as c:
        body = _problem(c.get("/boom"), 500)
    assert "kaput" not in body["detail"]  # internals stay in the log


def test_healthz_is_503_on_an_unmigrated_database(tmp_path: Any) -> None:
    from fastapi.testclient import TestClient

    from app.core.settings import Settings
    from app.main import create_app

    settings = Settings(
        env="test",
        database_url=f"sqlite:///{tmp_path}/empty.sqlite3",
        data_dir=tmp_path / "data",
        migrate_on_startup=False,
    )
    with TestClient(create_app(settings)) as c:
        body = _problem(c.get("/healthz"), 503)
    assert "robobarista db upgrade" in body["detail"]


def test_a_failing_commit_is_an_error_answer_not_a_success(settings: Any) -> None:
    """The session commits before the response leaves: a conflict at commit time is a 409."""
    from fastapi.testclient import TestClient

    from app.main import create_app
    from app.models import Worker

    app = create_app(settings)

    @app.post("/twice")
    def twice(session: SessionDep) -> dict[str, bool]:
        session.add(Worker(platform="invite", external_id="same"))
        session.add(Worker(platform="invite", external_id="same"))  # fails only at commit
        return {"saved": True}

    with TestClient(app) as c:
        body = _problem(c.post("/twice"), 409)
    assert "conflicts" in body["detail"]
