"""The crowd API session flow (docs/crowd-api.md) against the real app and database: stages,
tutorial checks, drafts round trip and conflicts, idempotent submissions (also doubled from two
threads), preview mode, completion hand-offs, ownership."""

from __future__ import annotations

import threading
import uuid
from typing import Any

from fastapi.testclient import TestClient
from sqlalchemy import select

from app.models import Demonstration
from tests.app.crowd_data import (
    auth,
    crowd_client,
    load,
    prolific,
    tasks_dataset,
    to_assignments,
)

A = "/api/v1/crowd/assignments"


def _wps(dx: float = 0.0) -> list[dict[str, Any]]:
    return [
        {"gripper": "open", "t": [dx, 0.0, 0.1], "q": [0.0, 0.0, 0.0, 1.0]},
        {"gripper": "closed", "t": [dx, 0.0, 0.0], "q": [0.0, 0.0, 0.0, 1.0]},
        {"gripper": "open", "t": [dx, 0.0, 0.1], "q": [0.0, 0.0, 0.0, 1.0]},
    ]


def _submit(
    c: TestClient, token: str, aid: int, ins: int, key: str | None = None, dx: float = 0.0
) -> Any:
    return c.post(
        f"{A}/{aid}/submissions",
        headers=auth(token),
        json={
            "instruction_id": ins,
            "submission_key": key or str(uuid.uuid4()),
            "waypoints": _wps(dx),
        },
    )


def test_stages_and_tutorial_checks(db: Any) -> None:
    load(db, tasks_dataset([0, 0, 0]))
    with crowd_client(db) as c:
        token = prolific(c, "w1")
        h = auth(token)
        task = c.get("/api/v1/crowd/tutorial", headers=h).json()
        assert task["id"] == 0 and task["tutorial"] is True and task["parts"]
        ins = task["instructions"][0]["id"]
        seed = task["seeds"][str(ins)]
        assert (
            c.get(f"/api/v1/crowd/tutorial/seed?instruction_id={ins}", headers=h).json()[
                "waypoints"
            ]
            == seed
        )
        body = {"instruction_id": ins, "seed": seed, "waypoints": seed}
        r = c.post("/api/v1/crowd/session/tutorial", headers=h, json=body)
        assert r.status_code == 409 and "walkthrough" in r.json()["detail"]
        # the editor cannot work before the tutorial is passed
        aid = c.get("/api/v1/crowd/session", headers=h).json()["assignments"][0]["id"]
        assert _submit(c, token, aid, 1).status_code == 409

        assert c.post("/api/v1/crowd/session/walkthrough", headers=h).json()["stage"] == "tutorial"
        r = c.post("/api/v1/crowd/session/tutorial", headers=h, json=body)
        assert r.status_code == 422
        assert r.json()["moved"] is False and r.json()["toggled"] is False
        assert "drag a waypoint" in r.json()["detail"] and "click the gripper" in r.json()["detail"]

        moved = [dict(w) for w in seed]
        moved[0] = {**moved[0], "t": [moved[0]["t"][0], moved[0]["t"][1] + 0.02, moved[0]["t"][2]]}
        r = c.post("/api/v1/crowd/session/tutorial", headers=h, json={**body, "waypoints": moved})
        assert r.status_code == 422 and r.json()["moved"] is True and r.json()["toggled"] is False

        toggled = [dict(w) for w in moved]
        toggled[0]["gripper"] = "closed" if toggled[0]["gripper"] == "open" else "open"
        r = c.post("/api/v1/crowd/session/tutorial", headers=h, json={**body, "waypoints": toggled})
        assert r.status_code == 200 and r.json()["stage"] == "assignments"


def test_drafts_round_trip_and_conflict(db: Any) -> None:
    load(db, tasks_dataset([0, 0]))
    with crowd_client(db, crowd_session_size=1) as c:
        token = prolific(c, "w1")
        aid = to_assignments(c, token)["assignments"][0]["id"]
        ins = c.get(f"{A}/{aid}", headers=auth(token)).json()["instructions"][1]["id"]
        assert c.get(f"{A}/{aid}/drafts", headers=auth(token)).json() == {"drafts": []}
        url = f"{A}/{aid}/drafts/{ins}"
        r1 = c.put(url, headers=auth(token), json={"waypoints": _wps(0.01), "rev": 2})
        r2 = c.put(url, headers=auth(token), json={"waypoints": _wps(0.02), "rev": 5})
        assert (r1.json()["rev"], r2.json()["rev"]) == (2, 5)
        assert (
            c.put(url, headers=auth(token), json={"waypoints": _wps(0.02), "rev": 5}).status_code
            == 200
        )  # a retry
        stale = c.put(url, headers=auth(token), json={"waypoints": _wps(0.03), "rev": 4})
        assert stale.status_code == 409
        assert stale.json()["current"]["rev"] == 5
        assert stale.json()["current"]["waypoints"] == _wps(0.02)
        got = c.get(f"{A}/{aid}/drafts", headers=auth(token)).json()["drafts"]
        assert [(d["instruction_id"], d["rev"], d["waypoints"]) for d in got] == [
            (ins, 5, _wps(0.02))
        ]
        # once submitted, the draft is final
        assert _submit(c, token, aid, ins).status_code == 201
        r = c.put(url, headers=auth(token), json={"waypoints": _wps(), "rev": 9})
        assert r.status_code == 409 and "already submitted" in r.json()["detail"]
        assert c.get(f"{A}/{aid}", headers=auth(token)).json()["instructions"][1]["submitted"]


def test_idempotent_submit(db: Any) -> None:
    load(db, tasks_dataset([0, 0]))
    with crowd_client(db, crowd_session_size=1) as c:
        token = prolific(c, "w1")
        aid = to_assignments(c, token)["assignments"][0]["id"]
        i1, i2 = (i["id"] for i in c.get(f"{A}/{aid}", headers=auth(token)).json()["instructions"])
        key = str(uuid.uuid4())
        first = _submit(c, token, aid, i1, key, dx=0.04)
        again = _submit(c, token, aid, i1, key, dx=0.04)
        assert (first.status_code, again.status_code) == (201, 200)
        assert first.json()["demonstration_id"] == again.json()["demonstration_id"]
        # the key of another demonstration, or a second demonstration of one instruction
        assert _submit(c, token, aid, i2, key).status_code == 409
        assert _submit(c, token, aid, i1).status_code == 409

        # a doubled click: two requests with one key at the same moment
        key2 = str(uuid.uuid4())
        barrier = threading.Barrier(2)
        codes: list[int] = []

        def click() -> None:
            barrier.wait()
            codes.append(_submit(c, token, aid, i2, key2).status_code)

        threads = [threading.Thread(target=click) for _ in range(2)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        assert sorted(codes) == [200, 201]
    with db.session() as s:
        rows = s.scalars(select(Demonstration).order_by(Demonstration.id)).all()
        assert [(d.instruction_id, d.source, d.status) for d in rows] == [
            (i1, "crowd", "pending"),
            (i2, "crowd", "pending"),
        ]
        assert rows[0].waypoints[0][:4] == [0.0, 0.04, 0.0, 0.1]
        assert rows[0].worker_id is not None and rows[0].assignment_id == aid


def test_preview_cannot_write(db: Any) -> None:
    load(db, tasks_dataset([0, 0]))
    with crowd_client(db) as c:
        r = c.get(
            "/start",
            params={
                "assignmentId": "ASSIGNMENT_ID_NOT_AVAILABLE",
                "hitId": "H1",
                "turkSubmitTo": "https://www.mturk.com",
            },
            follow_redirects=False,
        )
        token = r.headers["location"].split("session=")[1]
        h = auth(token)
        doc = c.get("/api/v1/crowd/session", headers=h).json()
        assert doc["preview"] is True and doc["stage"] == "assignments" and doc["assignments"]
        aid = doc["assignments"][0]["id"]
        task = c.get(f"{A}/{aid}", headers=h).json()  # looking is allowed
        ins = task["instructions"][0]["id"]
        assert c.get(f"{A}/{aid}/seed?instruction_id={ins}", headers=h).status_code == 200
        for r in (
            _submit(c, token, aid, ins),
            c.put(f"{A}/{aid}/drafts/{ins}", headers=h, json={"waypoints": _wps(), "rev": 1}),
            c.post(f"{A}/{aid}/complete", headers=h),
            c.post("/api/v1/crowd/session/walkthrough", headers=h),
        ):
            assert r.status_code == 403, r.text
            assert r.json()["title"] == "Preview mode"
    assert db.count(Demonstration) == 0


def test_completion_prolific_and_ownership(db: Any) -> None:
    load(db, tasks_dataset([0, 0, 0]))
    with crowd_client(db, crowd_session_size=1, prolific_completion_code="CODE42") as c:
        token = prolific(c, "w1")
        other = prolific(c, "w2")
        aid = to_assignments(c, token)["assignments"][0]["id"]
        assert c.get(f"{A}/{aid}", headers=auth(other)).status_code == 404
        assert _submit(c, other, aid, 1).status_code == 404
        ins = [i["id"] for i in c.get(f"{A}/{aid}", headers=auth(token)).json()["instructions"]]
        assert c.get(f"/complete?session={token}").status_code == 409
        assert _submit(c, token, aid, ins[0]).status_code == 201
        r = c.post(f"{A}/{aid}/complete", headers=auth(token))
        assert r.status_code == 409 and r.json()["missing_instruction_ids"] == [ins[1]]
        assert _submit(c, token, aid, ins[1]).status_code == 201
        doc = c.post(f"{A}/{aid}/complete", headers=auth(token)).json()
        assert doc["stage"] == "complete" and doc["current"] is None
        assert doc["progress"] == {"done": 1, "total": 1}
        assert doc["completion"] == {
            "kind": "prolific",
            "redirect_url": "https://app.prolific.com/submissions/complete?cc=CODE42",
            "form": None,
            "code": "CODE42",
        }
        assert c.post(f"{A}/{aid}/complete", headers=auth(token)).status_code == 200
        page = c.get(f"/complete?session={token}")
        assert page.status_code == 200 and "CODE42" in page.text
        assert "submissions/complete?cc=CODE42" in page.text


def test_completion_mturk_form(db: Any) -> None:
    load(db, tasks_dataset([0, 0]))
    with crowd_client(db, crowd_session_size=1) as c:
        r = c.get(
            "/start",
            params={
                "assignmentId": "ASG1",
                "hitId": "H1",
                "workerId": "W1",
                "turkSubmitTo": "https://workersandbox.mturk.com",
            },
            follow_redirects=False,
        )
        token = r.headers["location"].split("session=")[1]
        aid = to_assignments(c, token)["assignments"][0]["id"]
        for i in c.get(f"{A}/{aid}", headers=auth(token)).json()["instructions"]:
            assert _submit(c, token, aid, i["id"]).status_code == 201
        doc = c.post(f"{A}/{aid}/complete", headers=auth(token)).json()
        form = doc["completion"]["form"]
        assert form["action"] == "https://workersandbox.mturk.com/mturk/externalSubmit"
        assert form["fields"]["assignmentId"] == "ASG1"
        assert form["fields"]["completion_code"] == doc["completion"]["code"]
        page = c.get(f"/complete?session={token}").text
        assert 'action="https://workersandbox.mturk.com/mturk/externalSubmit"' in page
        assert 'name="assignmentId" value="ASG1"' in page


def test_pages_landing_and_editor_bundle(db: Any, tmp_path: Any) -> None:
    load(db, tasks_dataset([0]))
    with crowd_client(db, crowd_webclient_dist=tmp_path / "missing") as c:
        r = c.get("/editor/")
        assert r.status_code == 503 and "not built" in r.text
        assert c.get("/editor", follow_redirects=False).status_code == 307
        landing = c.get("/")
        assert landing.status_code == 200 and "PROLIFIC_PID={{%PROLIFIC_PID%}}" in landing.text
    dist = tmp_path / "dist"
    (dist / "assets").mkdir(parents=True)
    (dist / "index.html").write_text("<!doctype html><title>editor</title>")
    (dist / "assets" / "app-1234.js").write_text("console.log(1)")
    (tmp_path / "secret.txt").write_text("no")
    with crowd_client(db, crowd_webclient_dist=dist) as c:
        index = c.get("/editor/?session=x")
        assert "<title>editor</title>" in index.text
        assert index.headers["referrer-policy"] == "no-referrer"  # the token is in the URL
        assert "<title>editor</title>" in c.get("/editor/assignment/3").text  # client route
        js = c.get("/editor/assets/app-1234.js")
        assert js.status_code == 200 and "immutable" in js.headers["cache-control"]
        assert c.get("/editor/assets/nope.js").status_code == 404
        assert c.get("/editor/%2e%2e/secret.txt").text != "no"  # no escape from dist


def test_landing_trial_link_outside_production(db: Any) -> None:
    load(db, tasks_dataset([0, 0]))
    with crowd_client(db) as c:
        page = c.get("/").text
        assert 'href="/start?invite=demo-trial"' in page
        assert c.get("/").status_code == 200  # the invite exists once
        r = c.get("/start?invite=demo-trial", follow_redirects=False)
        assert r.status_code == 303


def test_trial_link_works_without_the_landing_page(db: Any) -> None:
    load(db, tasks_dataset([0, 0]))
    with crowd_client(db) as c:
        r = c.get("/start?invite=demo-trial", follow_redirects=False)
        assert r.status_code == 303 and r.headers["location"].startswith("/editor/?session=")
