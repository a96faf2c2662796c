"""Browser pages: landing (/), worker entry (/start), the editor bundle (/editor/), completion.

* ``GET /start?...`` parses the marketplace parameters (app/services/marketplace.py), starts or
  resumes the worker's session and answers ``303 See Other`` to ``/editor/?session=<token>``.
  Any problem (no or mixed parameters, an unknown invite, no work left, a blocked worker) is an
  HTML page with the reason and the matching status, never a stack trace.
* ``/editor/`` serves ``webclient/dist`` (Vite ``base: "/editor/"``): files that exist are sent
  (hashed ``assets/`` immutable-cached), any other path under /editor/ gets ``index.html``
  (client-side routes), and a missing bundle gives a 503 page that says how to build it.
* ``GET /complete?session=<token>`` shows the completion code and the marketplace hand-off
  (Prolific link, MTurk form POST to ``turkSubmitTo/mturk/externalSubmit``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

from fastapi import APIRouter, Query, Request
from fastapi.responses import FileResponse, HTMLResponse, RedirectResponse, Response
from fastapi.templating import Jinja2Templates
from sqlalchemy import func, select

from app.api.crowd import CfgDep
from app.core.db import SessionDep
from app.core.deps import SettingsDep
from app.models import Demonstration, Instruction, Object
from app.services import crowd_session as flow
from app.services.crowd_errors import CrowdError
from app.services.marketplace import MarketplaceError, parse_entry

TEMPLATES = Jinja2Templates(directory=str(Path(__file__).resolve().parents[1] / "templates"))
INVITE_COOKIE = "robobarista_invite_attempt"
IMMUTABLE = "public, max-age=31536000, immutable"

router = APIRouter(tags=["pages"], include_in_schema=False)


def _sentence(text: str) -> str:
    """Upper-case the first letter and end with a full stop (messages start lower-case)."""
    text = text[:1].upper() + text[1:]
    return text if text.endswith((".", "!", "?")) else text + "."


def message_page(
    request: Request, status: int, title: str, message: str, hint: str = ""
) -> HTMLResponse:
    return TEMPLATES.TemplateResponse(
        request,
        "message.html",
        {"title": title, "message": message, "hint": hint},
        status_code=status,
    )


@router.get("/", response_class=HTMLResponse)
def landing(request: Request, db: SessionDep, settings: SettingsDep) -> HTMLResponse:
    """What Robobarista is, how many tasks it holds, and the entry links for researchers.

    Outside production it also links a shared development invite (``demo-trial``), so that a
    person can go through the whole worker flow on the demo data without a marketplace."""
    counts = {
        "objects": db.scalar(select(func.count()).select_from(Object)) or 0,
        "instructions": db.scalar(select(func.count()).select_from(Instruction)) or 0,
        "crowd": db.scalar(
            select(func.count()).select_from(Demonstration).where(Demonstration.source == "crowd")
        )
        or 0,
    }
    base = str(request.base_url).rstrip("/")
    trial = None
    if settings.env != "production" and counts["instructions"]:
        trial = "/start?invite=" + flow.trial_invite(db).code
    return TEMPLATES.TemplateResponse(
        request, "landing.html", {"counts": counts, "base": base, "trial": trial}
    )


@router.get("/start")
def start(request: Request, db: SessionDep, settings: SettingsDep, cfg: CfgDep) -> Response:
    """Marketplace entry: start or resume the session, then 303 to the editor."""
    params: dict[str, list[str]] = {}
    for key, value in request.query_params.multi_items():
        params.setdefault(key, []).append(value)
    try:
        entry = parse_entry(params, mturk_submit_hosts=cfg.mturk_submit_hosts)
    except MarketplaceError as exc:
        return message_page(request, 400, "This link cannot start a task", _sentence(str(exc)))
    hint = request.cookies.get(INVITE_COOKIE) if entry.platform == "invite" else None
    is_trial = entry.platform == "invite" and entry.study == flow.TRIAL_INVITE
    if is_trial and settings.env != "production":
        flow.trial_invite(db)  # the development link works without visiting / first
    try:
        started = flow.start_session(db, entry, secret_key=settings.secret_key, cfg=cfg, hint=hint)
    except CrowdError as exc:
        return message_page(request, exc.status, exc.title, _sentence(exc.detail))
    response = RedirectResponse(f"/editor/?session={started.token}", status_code=303)
    if entry.platform == "invite" and started.session.external_session:
        response.set_cookie(
            INVITE_COOKIE,
            started.session.external_session,
            max_age=7 * 24 * 3600,
            httponly=True,
            samesite="lax",
            path="/start",
        )
    return response


@router.get("/complete", response_class=HTMLResponse)
def complete_page(
    request: Request,
    db: SessionDep,
    cfg: CfgDep,
    session: Annotated[str, Query(max_length=200)] = "",
) -> HTMLResponse:
    """The completion code and the hand-off to the marketplace."""
    try:
        row = flow.authenticate(db, session or None)
    except CrowdError as exc:
        return message_page(request, exc.status, exc.title, _sentence(exc.detail))
    if row.stage != "complete":
        return message_page(
            request,
            409,
            "Not finished yet",
            "This session still has tasks to do.",
            "Go back to the editor to finish them.",
        )
    doc: dict[str, Any] = flow.completion(row, cfg).as_json()
    done = sum(1 for a in row.assignments if a.state != "open")
    page = TEMPLATES.TemplateResponse(
        request,
        "complete.html",
        {"completion": doc, "done": done, "total": len(row.assignments)},
    )
    page.headers["Referrer-Policy"] = "no-referrer"
    return page


@router.get("/editor")
def editor_redirect(request: Request) -> RedirectResponse:
    query = request.url.query
    return RedirectResponse("/editor/" + (f"?{query}" if query else ""), status_code=307)


@router.get("/editor/{path:path}")
def editor(path: str, request: Request, cfg: CfgDep) -> Response:
    """The built web client; unknown paths fall back to index.html (client-side routes)."""
    dist = cfg.crowd_webclient_dist.resolve()
    index = dist / "index.html"
    if not index.is_file():
        return TEMPLATES.TemplateResponse(
            request, "editor_missing.html", {"dist": str(dist)}, status_code=503
        )
    if path:
        target = (dist / path).resolve()
        if target.is_relative_to(dist) and target.is_file():
            cache = IMMUTABLE if path.startswith("assets/") else "no-cache"
            return FileResponse(target, headers={"Cache-Control": cache})
        if path.startswith("assets/"):
            return message_page(request, 404, "Not found", f"No editor file {path}.")
    # the session token is in this page's URL: never send it on in a Referer
    headers = {"Cache-Control": "no-cache", "Referrer-Policy": "no-referrer"}
    return FileResponse(index, media_type="text/html", headers=headers)
