"""Marketplace entry parsing and completion hand-off (app/services/marketplace.py), plus the
/start page end to end for each marketplace (303 to the editor, or an HTML error page)."""

from __future__ import annotations

import pytest

from app.services.marketplace import (
    MTURK_PREVIEW_ASSIGNMENT,
    MarketplaceError,
    completion_for,
    derived_code,
    parse_entry,
)
from tests.app.crowd_data import auth, crowd_client, load, tasks_dataset

MTURK_HOSTS = ("www.mturk.com", "workersandbox.mturk.com")


def test_prolific_entry() -> None:
    e = parse_entry({"PROLIFIC_PID": "5f3c", "STUDY_ID": "st1", "SESSION_ID": "se1"})
    assert (e.platform, e.worker_id, e.study, e.attempt, e.preview) == (
        "prolific",
        "5f3c",
        "st1",
        "se1",
        False,
    )


@pytest.mark.parametrize(
    "params, message",
    [
        ({"PROLIFIC_PID": "p", "STUDY_ID": "s"}, "SESSION_ID is missing"),
        ({"PROLIFIC_PID": "p<script>", "STUDY_ID": "s", "SESSION_ID": "x"}, "not a valid id"),
        ({"PROLIFIC_PID": ["a", "b"], "STUDY_ID": "s", "SESSION_ID": "x"}, "given 2 times"),
        ({}, "no marketplace parameters"),
        ({"PROLIFIC_PID": "p", "workerId": "w"}, "mixes the parameters of Prolific and MTurk"),
        ({"invite": "bad code!"}, "malformed"),
    ],
)
def test_bad_entries_say_why(params: dict[str, object], message: str) -> None:
    with pytest.raises(MarketplaceError, match=message):
        parse_entry(params, mturk_submit_hosts=MTURK_HOSTS)  # type: ignore[arg-type]


def test_mturk_entry_and_preview() -> None:
    e = parse_entry(
        {
            "assignmentId": "A1",
            "hitId": "H1",
            "workerId": "W1",
            "turkSubmitTo": "https://workersandbox.mturk.com/",
        },
        mturk_submit_hosts=MTURK_HOSTS,
    )
    assert (e.platform, e.worker_id, e.study, e.attempt) == ("mturk", "W1", "H1", "A1")
    assert e.submit_to == "https://workersandbox.mturk.com" and not e.preview
    p = parse_entry(
        {"assignmentId": MTURK_PREVIEW_ASSIGNMENT, "hitId": "H1"}, mturk_submit_hosts=MTURK_HOSTS
    )
    assert p.preview and p.worker_id is None


@pytest.mark.parametrize(
    "url, message",
    [
        ("https://evil.example.com", "not an accepted marketplace"),
        ("http://www.mturk.com", "must use https"),
        ("https://www.mturk.com/?x=1", "plain base URL"),
        ("javascript:alert(1)", "absolute https URL"),
    ],
)
def test_turk_submit_to_is_checked(url: str, message: str) -> None:
    with pytest.raises(MarketplaceError, match=message):
        parse_entry(
            {"assignmentId": "A", "hitId": "H", "workerId": "W", "turkSubmitTo": url},
            mturk_submit_hosts=MTURK_HOSTS,
        )


def test_empty_host_list_accepts_any_https_marketplace() -> None:
    e = parse_entry(
        {
            "assignmentId": "A",
            "hitId": "H",
            "workerId": "W",
            "turkSubmitTo": "https://crowd.example.org",
        },
        mturk_submit_hosts=(),
    )
    assert e.submit_to == "https://crowd.example.org"


def test_completion_hand_offs() -> None:
    p = completion_for(
        platform="prolific",
        code="AB12",
        attempt="se1",
        submit_to=None,
        prolific_url="https://app.prolific.com/submissions/complete?cc={code}",
    )
    assert p.redirect_url == "https://app.prolific.com/submissions/complete?cc=AB12"
    m = completion_for(
        platform="mturk",
        code="C0DE",
        attempt="A1",
        submit_to="https://www.mturk.com",
        prolific_url="",
    )
    assert m.form == {
        "action": "https://www.mturk.com/mturk/externalSubmit",
        "method": "POST",
        "fields": {"assignmentId": "A1", "completion_code": "C0DE"},
    }
    i = completion_for(platform="invite", code="XYZ", attempt="c", submit_to=None, prolific_url="")
    assert (i.redirect_url, i.form, i.code) == (None, None, "XYZ")


def test_derived_codes_are_stable_and_secret_dependent() -> None:
    a = derived_code("k1", "prolific", "study")
    assert a == derived_code("k1", "prolific", "study") and len(a) == 10
    assert a != derived_code("k2", "prolific", "study")
    assert a != derived_code("k1", "prolific", "other")


# ---- /start end to end -------------------------------------------------------------------


def test_start_pages(db) -> None:  # type: ignore[no-untyped-def]
    load(db, tasks_dataset([0, 0, 1]))
    with crowd_client(db) as c:
        r = c.get("/start", follow_redirects=False)
        assert r.status_code == 400 and "text/html" in r.headers["content-type"]
        assert "carries no marketplace parameters" in r.text

        q = {"PROLIFIC_PID": "p1", "STUDY_ID": "s", "SESSION_ID": "x"}
        first = c.get("/start", params=q, follow_redirects=False)
        again = c.get("/start", params=q, follow_redirects=False)
        assert first.status_code == again.status_code == 303
        assert first.headers["location"] == again.headers["location"]  # resumed, same token
        token = first.headers["location"].split("session=")[1]
        doc = c.get("/api/v1/crowd/session", headers=auth(token)).json()
        assert (doc["platform"], doc["stage"], doc["preview"]) == ("prolific", "walkthrough", False)
        assert doc["progress"] == {"done": 0, "total": 2}

        other = c.get("/start", params={**q, "SESSION_ID": "y"}, follow_redirects=False)
        assert other.headers["location"] != first.headers["location"]  # a new attempt

        r = c.get("/start", params={"invite": "nosuchcode1"}, follow_redirects=False)
        assert r.status_code == 404 and "invite link is not valid" in r.text

        r = c.get(
            "/start",
            params={
                "assignmentId": "A",
                "hitId": "H",
                "workerId": "W",
                "turkSubmitTo": "https://evil.example.com",
            },
            follow_redirects=False,
        )
        assert r.status_code == 400 and "not an accepted marketplace" in r.text

        assert c.get("/api/v1/crowd/session").status_code == 401
        bad = c.get("/api/v1/crowd/session", headers=auth("forged"))
        assert bad.status_code == 401
        assert bad.headers["content-type"] == "application/problem+json"


def test_invite_links(db) -> None:  # type: ignore[no-untyped-def]
    from app.services.crowd_session import create_invite

    load(db, tasks_dataset([0, 0, 1, 1]))
    with db.session() as s:
        personal = create_invite(s, label="lab", max_sessions=1).code
        shared = create_invite(s, label="class", max_sessions=2).code
    with crowd_client(db, crowd_session_size=1) as c:
        a = c.get("/start", params={"invite": personal}, follow_redirects=False)
        b = c.get("/start", params={"invite": personal}, follow_redirects=False)
        assert a.status_code == b.status_code == 303
        assert a.headers["location"] == b.headers["location"]  # a personal link resumes

        s1 = c.get("/start", params={"invite": shared}, follow_redirects=False)
        assert s1.status_code == 303
        s1_again = c.get("/start", params={"invite": shared}, follow_redirects=False)
        assert s1_again.headers["location"] == s1.headers["location"]  # cookie: same browser
        c.cookies.clear()
        s2 = c.get("/start", params={"invite": shared}, follow_redirects=False)
        assert s2.status_code == 303 and s2.headers["location"] != s1.headers["location"]
        c.cookies.clear()
        s3 = c.get("/start", params={"invite": shared}, follow_redirects=False)
        assert s3.status_code == 410 and "used as often as it allows" in s3.text


def test_invite_command_prints_a_working_link(db) -> None:  # type: ignore[no-untyped-def]
    import os

    from typer.testing import CliRunner

    import app.cli.crowd  # noqa: F401  (registers `invite`)
    from app.cli import cli

    load(db, tasks_dataset([0, 0]))
    env = {**os.environ, "ROBOBARISTA_DATABASE_URL": db.url}
    r = CliRunner().invoke(
        cli, ["invite", "create", "--max-sessions", "1", "--base-url", "https://x.org/"], env=env
    )
    assert r.exit_code == 0, r.output
    link = r.output.strip()
    assert link.startswith("https://x.org/start?invite=")
    with crowd_client(db) as c:
        ok = c.get("/start?" + link.split("?", 1)[1], follow_redirects=False)
        assert ok.status_code == 303
