"""Server-side waypoint rules (app/services/waypoints.py) and their 422 answers through the API;
a rejected submission loses nothing of the draft."""

from __future__ import annotations

import json
import math
import uuid
from typing import Any

import pytest

from app.models import Demonstration
from app.services.waypoints import MAX_WAYPOINTS, WaypointError, check_waypoints
from tests.app.crowd_data import auth, crowd_client, load, prolific, tasks_dataset, to_assignments

OK = {"gripper": "open", "t": [0.0, 0.0, 0.1], "q": [0.0, 0.0, 0.0, 1.0]}


def wp(**kw: Any) -> dict[str, Any]:
    return {**OK, **kw}


def test_a_good_trajectory_is_normalised() -> None:
    named, rows = check_waypoints([wp(), wp(gripper="closed", q=[0, 0, 0, 1.004])])
    assert rows.shape == (2, 8) and rows[1, 0] == 1
    assert math.isclose(sum(x * x for x in named[1]["q"]), 1.0)


@pytest.mark.parametrize(
    "waypoints, message",
    [
        ("nope", "expected a list"),
        ([OK], "at least 2 waypoints"),
        ([OK] * (MAX_WAYPOINTS + 1), "at most 200"),
        ([OK, 3], r"waypoints\[1\]: expected an object"),
        ([OK, {"gripper": "open", "t": [0, 0, 0]}], r"waypoints\[1\]: missing q"),
        ([OK, wp(extra=1)], "unknown field extra"),
        ([OK, wp(gripper="half")], "is not one of open, closed, holding"),
        ([OK, wp(t=[0, 0])], r"waypoints\[1\].t: expected a list of 3"),
        ([OK, wp(t=[0, "1", 0])], "is not a number"),
        ([OK, wp(t=[0, True, 0])], "is not a number"),
        ([OK, wp(t=[0, float("nan"), 0])], "not a finite number"),
        ([OK, wp(q=[0, 0, 0, float("inf")])], "not a finite number"),
        ([OK, wp(q=[0, 0, 0, 0])], "zero length"),
        ([OK, wp(q=[0, 0, 0, 2])], "has length 2"),
        ([OK, wp(t=[0.0, -0.61, 0.0])], r"y=-0.610 m is outside the workspace"),
    ],
)
def test_each_rule_names_the_waypoint(waypoints: Any, message: str) -> None:
    with pytest.raises(WaypointError, match=message):
        check_waypoints(waypoints)


def test_drafts_may_be_short() -> None:
    assert check_waypoints([], min_count=0)[1].shape == (0, 8)


def test_api_422s_keep_the_draft(db: Any) -> None:
    load(db, tasks_dataset([0, 0]))
    with crowd_client(db, crowd_session_size=1) as c:
        token = prolific(c, "w1")
        doc = to_assignments(c, token)
        aid = doc["assignments"][0]["id"]
        task = c.get(f"/api/v1/crowd/assignments/{aid}", headers=auth(token)).json()
        ins = task["instructions"][0]["id"]
        draft = [wp(), wp(gripper="closed", t=[0.05, 0.0, 0.0])]
        r = c.put(
            f"/api/v1/crowd/assignments/{aid}/drafts/{ins}",
            headers=auth(token),
            json={"waypoints": draft, "rev": 3},
        )
        assert r.status_code == 200 and r.json()["rev"] == 3

        url = f"/api/v1/crowd/assignments/{aid}/submissions"
        cases = [
            ([wp(), wp(q=[0, 0, 0, 0])], "zero length"),
            ([wp(), wp(t=[0.0, 0.0, 0.9])], "outside the workspace"),
            ([wp()], "at least 2 waypoints"),
        ]
        for waypoints, message in cases:
            r = c.post(
                url,
                headers=auth(token),
                json={
                    "instruction_id": ins,
                    "submission_key": str(uuid.uuid4()),
                    "waypoints": waypoints,
                },
            )
            assert r.status_code == 422, r.text
            assert r.headers["content-type"] == "application/problem+json"
            assert message in r.json()["detail"]
        # NaN is not JSON, but Python's parser accepts it: the server must still refuse it
        body = json.dumps(
            {
                "instruction_id": ins,
                "submission_key": str(uuid.uuid4()),
                "waypoints": [wp(), wp(t=[0.0, float("nan"), 0.0])],
            }
        )
        r = c.post(url, headers={**auth(token), "Content-Type": "application/json"}, content=body)
        assert r.status_code == 422 and "not a finite number" in r.json()["detail"]
        r = c.post(
            url,
            headers=auth(token),
            json={
                "instruction_id": ins,
                "submission_key": "not-a-uuid",
                "waypoints": draft,
            },
        )
        assert r.status_code == 422 and "UUID" in r.json()["detail"]
        r = c.post(url, headers=auth(token), json={"instruction_id": ins})
        assert r.status_code == 422 and "waypoints" in r.json()["detail"]
        r = c.post(
            url,
            headers=auth(token),
            json={
                "instruction_id": 999,
                "submission_key": str(uuid.uuid4()),
                "waypoints": draft,
            },
        )
        assert r.status_code == 422 and "not part of this assignment" in r.json()["detail"]
        r = c.put(
            f"/api/v1/crowd/assignments/{aid}/drafts/{ins}",
            headers=auth(token),
            json={"waypoints": [wp(q=[0, 0, 0, 0])], "rev": 4},
        )
        assert r.status_code == 422 and "draft not saved" in r.json()["detail"]

        drafts = c.get(f"/api/v1/crowd/assignments/{aid}/drafts", headers=auth(token)).json()
        assert drafts["drafts"][0]["rev"] == 3
        assert drafts["drafts"][0]["waypoints"] == draft
    assert db.count(Demonstration) == 0
