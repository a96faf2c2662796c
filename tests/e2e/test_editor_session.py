"""End to end in headless Chromium against a real uvicorn server and database (issue 5 Tests).

A worker enters through a Prolific link, does the walkthrough and the tutorial (moves a
waypoint, clicks the gripper in the 3-D view), opens the assignment, selects an instruction,
adds a waypoint on a grey mark of the edit bar and moves it, toggles the gripper, plays,
reloads in the middle (the draft survives), submits while the first answer is lost on the way
back (the retried submit stores one row), finishes and reaches the Prolific hand-off; the
database then holds the demonstration with exactly the edited values. A preview (MTurk
ASSIGNMENT_ID_NOT_AVAILABLE) shows the task and cannot submit.

Edits go through the page's real controls where a person would use them (edit-bar marks, the
``+`` bubble, the gripper in the viewer, toolbar buttons, play) and through
``window.__robobarista`` (webclient/src/ui/hooks.ts) only for the gizmo drag, which the hook
performs through the same SetPoseCommand as the mouse.
"""

from __future__ import annotations

from typing import Any
from urllib.parse import parse_qs, urlparse

import numpy as np
import pytest
from sqlalchemy import select

from app.crowd_models import Draft
from app.models import Demonstration

pytestmark = [pytest.mark.browser, pytest.mark.timeout(240)]

HOOK = "window.__robobarista"
NAMES = ("open", "closed", "holding")


def wait_ready(page: Any, view: str) -> None:
    page.wait_for_function(
        f"() => {HOOK} && {HOOK}.ready && {HOOK}.view === {view!r}", timeout=30_000
    )


def hook(page: Any, expr: str) -> Any:
    return page.evaluate(f"() => {HOOK}.{expr}")


def rows(named: list[dict[str, Any]]) -> np.ndarray:
    return np.array([[NAMES.index(w["gripper"]), *w["t"], *w["q"]] for w in named])


SHOWS = """(exp) => {
    const w = window.__robobarista.waypoints;
    const near = (a, b) => a.every((x, k) => Math.abs(x - b[k]) < 1e-9);
    const same = (p, e) => p.gripper === e.gripper && near(p.t, e.t) && near(p.q, e.q);
    return w.length === exp.length && w.every((p, i) => same(p, exp[i]));
}"""


def wait_shows(page: Any, expected: list[dict[str, Any]]) -> None:
    """Wait until the editor holds exactly ``expected`` (named waypoints)."""
    page.wait_for_function(SHOWS, arg=expected, timeout=15_000)


def seed_of(page: Any, token: str, instruction_id: int) -> list[dict[str, Any]]:
    """The seed the server issued for an instruction of the current assignment."""
    seed: list[dict[str, Any]] = page.evaluate(
        """async ([token, aid, ins]) => (await (await fetch(
            `/api/v1/crowd/assignments/${aid}/seed?instruction_id=${ins}`,
            {headers: {'X-Session-Token': token}})).json()).waypoints""",
        [token, hook(page, "taskId"), instruction_id],
    )
    return seed


def flush(page: Any) -> None:
    page.evaluate(f"() => {HOOK}.flush()")
    page.wait_for_function(f"() => {HOOK}.saveState === 'saved'", timeout=15_000)


def test_prolific_worker_full_session(crowd_server: Any, page: Any, shot: Any) -> None:
    base = crowd_server.url
    page.goto(f"{base}/start?PROLIFIC_PID=e2e-worker&STUDY_ID=study1&SESSION_ID=attempt1")
    page.wait_for_url("**/editor/?session=*")
    token = parse_qs(urlparse(page.url).query)["session"][0]

    # walkthrough: click through every step
    page.wait_for_selector("[data-testid=walkthrough]")
    shot(page, "01-walkthrough")
    for _ in range(12):
        if page.locator("[data-testid=walkthrough]").count() == 0:
            break
        page.click("[data-testid=walkthrough-next]")
    wait_ready(page, "tutorial")

    # tutorial: select a waypoint on the edit bar, move it, click the gripper in the viewer
    page.click("[data-testid=editbar-mark-0]")
    assert hook(page, "selected") == 0
    assert page.evaluate(f"() => {HOOK}.moveSelected([0.02, 0.0, 0.0])")
    before = hook(page, "waypoints")[0]["gripper"]
    xy = hook(page, "gripperOnScreen()")
    page.mouse.click(xy["x"], xy["y"])
    page.wait_for_function(f"() => {HOOK}.waypoints[0].gripper !== {before!r}", timeout=5_000)
    page.wait_for_selector("[data-testid=check-moved].ok")
    page.wait_for_selector("[data-testid=check-toggled].ok")
    shot(page, "02-tutorial")
    page.click("[data-testid=submit]")
    wait_ready(page, "assignment")

    # the assignment: pick the last instruction of the manual
    items = page.locator("[data-testid^=instruction-]")
    assert items.count() >= 1
    last = items.nth(items.count() - 1)
    ins_id = int(last.get_attribute("data-testid").rsplit("-", 1)[1])
    last.click()
    wait_shows(page, seed_of(page, token, ins_id))
    assert hook(page, "instructionId") == ins_id
    assert "from" in page.locator("[data-testid=seed-source]").inner_text()
    n0 = len(hook(page, "waypoints"))

    # add a waypoint: hover a grey (interpolated) mark, click "+"
    grey = page.locator("[data-testid^=editbar-sample-]").first
    grey.hover()
    page.click("[data-testid=editbar-insert]")
    after = hook(page, "waypoints")
    assert len(after) == n0 + 1
    # select the new waypoint (it lies on the segment of its neighbours) by its edit-bar mark
    page.click(f"[data-testid=editbar-mark-{_new_index(rows(after), n0)}]")
    sel = hook(page, "selected")
    start = rows(hook(page, "waypoints"))[sel]
    assert page.evaluate(f"() => {HOOK}.moveSelected([0.03, -0.02, 0.01])")
    page.click("[data-testid=gripper-toggle]")
    edited = hook(page, "waypoints")
    er = rows(edited)
    assert np.allclose(er[sel, 1:4], start[1:4] + [0.03, -0.02, 0.01], atol=1e-9)
    assert er[sel, 0] != start[0]

    # play: the playhead runs along the path, then stops
    page.click("[data-testid=play]")
    page.wait_for_function(f"() => {HOOK}.playing && {HOOK}.playhead > 0", timeout=5_000)
    page.wait_for_function(f"() => !{HOOK}.playing", timeout=30_000)
    shot(page, "03-edited")

    # reload in the middle: the draft is on the server and comes back
    flush(page)
    with crowd_server.db.session() as s:
        draft = s.scalar(select(Draft).where(Draft.instruction_id == ins_id))
        assert draft is not None and np.allclose(rows(draft.waypoints), er, atol=1e-9)
    page.reload()
    wait_ready(page, "assignment")
    page.click(f"[data-testid=instruction-{ins_id}]")
    wait_shows(page, edited)
    assert "resumed" in page.locator("[data-testid=seed-source]").inner_text()

    # submit; the first answer is lost on its way back, the editor retries with the same key
    seen: list[str] = []

    def lose_first_answer(route: Any) -> None:
        seen.append(route.request.post_data_json["submission_key"])
        response = route.fetch()
        if len(seen) == 1:
            route.abort("connectionreset")
        else:
            route.fulfill(response=response)

    page.route("**/submissions", lose_first_answer)
    page.click("[data-testid=submit]")
    page.wait_for_function(f"() => {HOOK}.lastDemonstrationId !== null", timeout=30_000)
    assert len(seen) >= 2 and len(set(seen)) == 1
    page.unroute("**/submissions")
    with crowd_server.db.session() as s:
        mine = s.scalars(
            select(Demonstration).where(
                Demonstration.instruction_id == ins_id,
                Demonstration.source == "crowd",
                Demonstration.assignment_id.is_not(None),
            )
        ).all()
        assert len(mine) == 1
        assert mine[0].id == hook(page, "lastDemonstrationId")
        assert np.allclose(np.array(mine[0].waypoints), er, atol=1e-9)
        assert mine[0].status == "pending" and mine[0].submission_key == seen[0]

    # the other instructions as seeded, then finish: the Prolific hand-off
    next_button = page.locator("[data-testid=next-assignment]")
    for _ in range(items.count() - 1):
        page.wait_for_function(f"() => {HOOK}.instructionId !== {ins_id}")
        current = hook(page, "instructionId")
        wait_shows(page, seed_of(page, token, current))
        done = hook(page, "lastDemonstrationId")
        page.click("[data-testid=submit]")
        page.wait_for_function(f"() => {HOOK}.lastDemonstrationId !== {done}")
        ins_id = current
    next_button.wait_for(state="visible")
    page.click("[data-testid=next-assignment]")
    page.wait_for_selector("[data-testid=completion]")
    assert page.locator("[data-testid=completion-code]").inner_text() == "E2ECODE"
    link = page.locator("[data-testid=completion-link]").get_attribute("href")
    assert link == "https://app.prolific.com/submissions/complete?cc=E2ECODE"
    shot(page, "04-complete")
    assert not page.errors  # type: ignore[attr-defined]


def _new_index(r: np.ndarray, n0: int) -> int:
    """Index of the inserted waypoint: the one lying on the segment of its neighbours."""
    for k in range(1, len(r) - 1):
        a, b, c = r[k - 1, 1:4], r[k, 1:4], r[k + 1, 1:4]
        ab, ac = b - a, c - a
        if np.linalg.norm(np.cross(ab, ac)) < 1e-9 and 0 < np.dot(ab, ac) < np.dot(ac, ac):
            return k
    raise AssertionError(f"no inserted waypoint among {len(r)} (had {n0})")


def test_preview_cannot_submit(crowd_server: Any, page: Any, shot: Any) -> None:
    base = crowd_server.url
    page.goto(
        f"{base}/start?assignmentId=ASSIGNMENT_ID_NOT_AVAILABLE&hitId=HIT1"
        "&turkSubmitTo=https://workersandbox.mturk.com"
    )
    page.wait_for_url("**/editor/?session=*")
    wait_ready(page, "assignment")
    assert hook(page, "preview") is True and hook(page, "readOnly") is True
    page.wait_for_selector("[data-testid=banner]", state="visible")
    assert "Preview" in page.locator("[data-testid=banner]").inner_text()
    submit = page.locator("[data-testid=submit]")
    assert not submit.is_visible() or submit.is_disabled()
    page.click("[data-testid=editbar-mark-0]", force=True)
    assert page.evaluate(f"() => {HOOK}.moveSelected([0.05, 0, 0])") is False
    # even a hand-made request is refused by the server
    token = parse_qs(urlparse(page.url).query)["session"][0]
    status = page.evaluate(
        """async ([token, ins]) => {
            const s = await (await fetch('/api/v1/crowd/session',
                {headers: {'X-Session-Token': token}})).json();
            const r = await fetch(`/api/v1/crowd/assignments/${s.assignments[0].id}/submissions`, {
                method: 'POST',
                headers: {'X-Session-Token': token, 'Content-Type': 'application/json'},
                body: JSON.stringify({instruction_id: ins, submission_key: crypto.randomUUID(),
                    waypoints: window.__robobarista.waypoints})});
            return r.status;
        }""",
        [token, hook(page, "instructionId")],
    )
    assert status == 403
    shot(page, "05-preview")
    with crowd_server.db.session() as s:
        assert not s.scalars(
            select(Demonstration).where(Demonstration.assignment_id.is_not(None))
        ).all()
