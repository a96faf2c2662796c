"""Crowd API for the editor (docs/crowd-api.md): session, tutorial, assignments, drafts,
seeds, submissions. Thin: each route authenticates the ``X-Session-Token``, calls one service
function and shapes its answer; every :class:`~app.services.crowd_errors.CrowdError` leaves as
``application/problem+json``.
"""

from __future__ import annotations

from collections.abc import Callable, Coroutine
from typing import Annotated, Any

from fastapi import APIRouter, Depends, Header, Query, Request, Response
from fastapi.responses import JSONResponse
from fastapi.routing import APIRoute
from pydantic import BaseModel, Field

from app.api.errors import PROBLEM_BASE, PROBLEM_MEDIA_TYPE
from app.api.objects import IdPath
from app.core.db import SessionDep
from app.core.deps import SettingsDep
from app.crowd_settings import CrowdSettings, get_crowd_settings
from app.models import CrowdSession
from app.services import crowd_session as flow
from app.services import drafts, seeds, submission, tutorial
from app.services.crowd_errors import CrowdError, Invalid
from app.services.model_seeds import model_seeder
from app.services.waypoints import WaypointError, check_waypoints, rows_from_named


def problem(exc: CrowdError) -> JSONResponse:
    """The problem+json response of a service error (extra members kept, e.g. ``current``)."""
    body: dict[str, Any] = {
        "type": PROBLEM_BASE + exc.slug,
        "title": exc.title,
        "status": exc.status,
        "detail": exc.detail,
        **exc.extra,
    }
    return JSONResponse(body, status_code=exc.status, media_type=PROBLEM_MEDIA_TYPE)


class CrowdRoute(APIRoute):
    """An APIRoute whose service errors become problem responses (no global handler needed)."""

    def get_route_handler(self) -> Callable[[Request], Coroutine[Any, Any, Response]]:
        handler = super().get_route_handler()

        async def run(request: Request) -> Response:
            try:
                return await handler(request)
            except CrowdError as exc:
                return problem(exc)

        return run


router = APIRouter(prefix="/api/v1/crowd", tags=["crowd"], route_class=CrowdRoute)


def get_cfg(request: Request) -> CrowdSettings:
    """Crowd settings of this app (``app.state.crowd_settings``) or of the environment."""
    cfg = getattr(request.app.state, "crowd_settings", None)
    return cfg if isinstance(cfg, CrowdSettings) else get_crowd_settings()


CfgDep = Annotated[CrowdSettings, Depends(get_cfg)]


def current_session(
    db: SessionDep,
    x_session_token: Annotated[str | None, Header(description="Token from /start.")] = None,
) -> CrowdSession:
    return flow.authenticate(db, x_session_token)


CurrentDep = Annotated[CrowdSession, Depends(current_session)]
InstructionQuery = Annotated[int, Query(ge=1, le=2**31 - 1, description="Instruction id.")]


class TutorialBody(BaseModel):
    instruction_id: int = Field(ge=1, le=2**31 - 1)
    seed: list[Any] | None = Field(None, description="The seed the editor started from.")
    waypoints: list[Any]


class DraftBody(BaseModel):
    waypoints: list[Any]
    rev: int = Field(ge=1, le=2**31 - 1, description="The editor's change counter.")


class SubmissionBody(BaseModel):
    instruction_id: int = Field(ge=1, le=2**31 - 1)
    submission_key: str = Field(max_length=64, description="A UUID made once per submit.")
    waypoints: list[Any]


def _session_doc(
    db: SessionDep, row: CrowdSession, settings: SettingsDep, cfg: CrowdSettings
) -> dict[str, Any]:
    db.refresh(row)
    return flow.session_json(row, flow.token_of(row, settings.secret_key), cfg)


@router.get("/session", summary="The worker's session")
def get_session_doc(
    row: CurrentDep, db: SessionDep, settings: SettingsDep, cfg: CfgDep
) -> dict[str, Any]:
    """Stage, assignments with their states, progress and the completion hand-off."""
    return _session_doc(db, row, settings, cfg)


@router.post("/session/walkthrough", summary="Walkthrough seen")
def post_walkthrough(
    row: CurrentDep, db: SessionDep, settings: SettingsDep, cfg: CfgDep
) -> dict[str, Any]:
    """Advance from ``walkthrough`` to ``tutorial`` (idempotent)."""
    flow.advance_walkthrough(db, row)
    return _session_doc(db, row, settings, cfg)


@router.get("/tutorial", summary="The tutorial task")
def get_tutorial(row: CurrentDep, db: SessionDep, cfg: CfgDep) -> dict[str, Any]:
    """An assignment-shaped task (``id`` 0) on the tutorial object."""
    manual = flow.tutorial_manual(db, cfg)
    doc = flow.task_json(task_id=0, state="open", manual=manual, submitted=set())
    doc["tutorial"] = True
    doc["seeds"] = {
        str(ins.id): seeds.issued_seed(
            db, row, slot=f"tutorial:i{ins.id}", instruction=ins
        ).waypoints
        for ins in manual.instructions
    }
    return doc


@router.get("/tutorial/seed", summary="Seed of a tutorial instruction")
def get_tutorial_seed(
    instruction_id: InstructionQuery, row: CurrentDep, db: SessionDep, cfg: CfgDep
) -> dict[str, Any]:
    """The seed the tutorial starts from; the tutorial check compares against it."""
    ins = flow.instruction_in(flow.tutorial_manual(db, cfg), instruction_id)
    return seeds.issued_seed(db, row, slot=f"tutorial:i{ins.id}", instruction=ins).as_json()


@router.post("/session/tutorial", summary="Submit the tutorial")
def post_tutorial(
    body: TutorialBody, row: CurrentDep, db: SessionDep, settings: SettingsDep, cfg: CfgDep
) -> dict[str, Any]:
    """Pass when a waypoint moved >= 1 cm from the seed's path and the gripper was toggled."""
    if not flow.tutorial_pending(row):
        return _session_doc(db, row, settings, cfg)
    ins = flow.instruction_in(flow.tutorial_manual(db, cfg), body.instruction_id)
    issued = seeds.issued_seed(db, row, slot=f"tutorial:i{ins.id}", instruction=ins)
    try:
        _, edited = check_waypoints(body.waypoints)
    except WaypointError as exc:
        raise Invalid(f"tutorial not passed: {exc}") from None
    result = tutorial.check(rows_from_named(issued.waypoints), edited)
    if not result.passed:
        raise Invalid(
            f"tutorial not passed yet: {result.failure()}",
            moved=result.moved,
            toggled=result.toggled,
        )
    flow.pass_tutorial(db, row, {"moved_m": result.moved_m, "instruction_id": ins.id})
    return _session_doc(db, row, settings, cfg)


@router.get("/assignments/{assignment_id}", summary="One assignment")
def get_assignment(assignment_id: IdPath, row: CurrentDep, db: SessionDep) -> dict[str, Any]:
    """The object (cloud URL), its parts with frames, the manual and its instructions."""
    a = flow.owned_assignment(db, row, assignment_id)
    done = flow.submitted_instructions(db, a.id)
    state = "open" if a.state == "open" else "submitted"
    return flow.task_json(task_id=a.id, state=state, manual=a.manual, submitted=done)


@router.get("/assignments/{assignment_id}/seed", summary="Seed trajectory")
def get_seed(
    assignment_id: IdPath,
    instruction_id: InstructionQuery,
    request: Request,
    row: CurrentDep,
    db: SessionDep,
    cfg: CfgDep,
) -> dict[str, Any]:
    """Another object's demonstration of a similar instruction, same fold (or the model's)."""
    a = flow.owned_assignment(db, row, assignment_id)
    ins = flow.instruction_in(a.manual, instruction_id)
    model = model_seeder(request.app.state, cfg)
    return seeds.issued_seed(
        db, row, slot=f"a{a.id}:i{ins.id}", instruction=ins, model=model
    ).as_json()


@router.get("/assignments/{assignment_id}/drafts", summary="Saved drafts")
def get_drafts(assignment_id: IdPath, row: CurrentDep, db: SessionDep) -> dict[str, Any]:
    """Every autosaved draft of this assignment."""
    a = flow.owned_assignment(db, row, assignment_id)
    return {"drafts": [drafts.draft_json(d) for d in drafts.list_drafts(db, a)]}


@router.put("/assignments/{assignment_id}/drafts/{instruction_id}", summary="Autosave")
def put_draft(
    assignment_id: IdPath,
    instruction_id: IdPath,
    body: DraftBody,
    row: CurrentDep,
    db: SessionDep,
) -> dict[str, Any]:
    """Save the draft; 409 with ``current`` when another tab saved a newer one."""
    a = flow.writable_assignment(db, row, assignment_id)
    d = drafts.save_draft(
        db, a, instruction_id=instruction_id, waypoints=body.waypoints, rev=body.rev
    )
    return {"rev": d.rev, "saved_at": d.saved_at.isoformat()}


@router.post(
    "/assignments/{assignment_id}/submissions", summary="Submit a demonstration", status_code=201
)
def post_submission(
    assignment_id: IdPath,
    body: SubmissionBody,
    response: Response,
    row: CurrentDep,
    db: SessionDep,
) -> dict[str, Any]:
    """201 with the new id; 200 with the same id when the submission_key was seen before."""
    slot = f"a{assignment_id}:i{body.instruction_id}"
    done = submission.submit(
        db,
        row,
        assignment_id,
        instruction_id=body.instruction_id,
        submission_key=body.submission_key,
        waypoints=body.waypoints,
        seed=seeds.remembered_seed(row, slot),
    )
    if not done.created:
        response.status_code = 200
    return {"demonstration_id": done.demonstration.id, "created": done.created}


@router.post("/assignments/{assignment_id}/complete", summary="Finish an assignment")
def post_complete(
    assignment_id: IdPath, row: CurrentDep, db: SessionDep, settings: SettingsDep, cfg: CfgDep
) -> dict[str, Any]:
    """Close the assignment (all instructions submitted); the last one completes the session."""
    flow.complete_assignment(db, row, assignment_id, secret_key=settings.secret_key, cfg=cfg)
    return _session_doc(db, row, settings, cfg)
