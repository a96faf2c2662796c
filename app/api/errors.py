"""Every error leaves the service as ``application/problem+json`` (RFC 9457) a person can read.

Body: ``{"type", "title", "status", "detail"}`` and, for invalid input, ``"errors": [{"field",
"message"}]``. Routes raise :class:`Problem` (or the helpers :func:`not_found`,
:func:`invalid`); FastAPI's validation errors are rewritten into sentences naming the field;
Starlette's own HTTP errors (unknown route, wrong method) get the same shape; a database
integrity error (a duplicate or a dangling reference, typically a race) is a 409. A catch-all turns
an unexpected exception into a logged 500 problem; tests make sure no route reaches it.

A path parameter that does not parse as an id (``/api/v1/objects/abc``) names no resource, so it
is answered with 404, not 422.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from http import HTTPStatus
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from sqlalchemy.exc import IntegrityError
from starlette.exceptions import HTTPException as StarletteHTTPException

logger = logging.getLogger("app.errors")

PROBLEM_MEDIA_TYPE = "application/problem+json"
PROBLEM_BASE = "https://robobarista.dev/problems/"


class Problem(Exception):
    """An HTTP error with a human message: ``raise Problem(404, "No object with id 7")``."""

    def __init__(
        self,
        status: int,
        detail: str,
        *,
        type: str | None = None,
        title: str | None = None,
        errors: Sequence[dict[str, str]] | None = None,
        headers: dict[str, str] | None = None,
    ) -> None:
        super().__init__(detail)
        self.status = status
        self.detail = detail
        self.type = type or _default_type(status)
        self.title = title or HTTPStatus(status).phrase
        self.errors = list(errors) if errors is not None else None
        self.headers = headers


def _default_type(status: int) -> str:
    return PROBLEM_BASE + HTTPStatus(status).phrase.lower().replace(" ", "-").replace("'", "")


def not_found(kind: str, ident: object) -> Problem:
    """404 for a resource that does not exist: ``not_found("object", 7)``."""
    return Problem(404, f"No {kind} with id {ident!r} exists.")


def invalid(detail: str, *, field: str | None = None) -> Problem:
    """422 for input that parsed but makes no sense (an unknown part, a bad trajectory...)."""
    errors = [{"field": field, "message": detail}] if field else None
    return Problem(422, detail, type=PROBLEM_BASE + "invalid-input", errors=errors)


def problem_response(problem: Problem) -> JSONResponse:
    body: dict[str, Any] = {
        "type": problem.type,
        "title": problem.title,
        "status": problem.status,
        "detail": problem.detail,
    }
    if problem.errors is not None:
        body["errors"] = problem.errors
    return JSONResponse(
        body, status_code=problem.status, media_type=PROBLEM_MEDIA_TYPE, headers=problem.headers
    )


def _field_name(loc: Sequence[int | str]) -> tuple[str, str]:
    """(where, dotted field) from a pydantic error location like ('body', 'waypoints', 2, 't')."""
    if not loc:
        return "request", ""
    where = str(loc[0])
    parts: list[str] = []
    for item in loc[1:]:
        if isinstance(item, int):
            parts.append(f"[{item}]")
        else:
            parts.append(("." if parts else "") + str(item))
    return where, "".join(parts)


def _sentence(error: dict[str, Any]) -> tuple[str, str]:
    where, field = _field_name(tuple(error.get("loc", ())))
    message = str(error.get("msg", "is invalid"))
    if error.get("type") == "missing":
        message = "is required"
    elif "input" in error and error.get("type") not in {"json_invalid"}:
        shown = repr(error["input"])
        if len(shown) <= 60:
            message = f"{message} (got {shown})"
    label = {
        "body": f"body field '{field}'" if field else "request body",
        "path": f"path parameter '{field}'",
        "query": f"query parameter '{field}'",
        "header": f"header '{field}'",
        "cookie": f"cookie '{field}'",
    }.get(where, field or where)
    return field or where, f"{label}: {message}"


async def _validation_handler(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, RequestValidationError)
    errors = list(exc.errors())
    if errors and all(tuple(e.get("loc", ("",)))[0] == "path" for e in errors):
        names = ", ".join(_field_name(tuple(e["loc"]))[1].replace("_", " ") for e in errors)
        values = ", ".join(repr(e.get("input")) for e in errors)
        return problem_response(
            Problem(404, f"Nothing found at {request.url.path}: {values} is not a valid {names}.")
        )
    items = [_sentence(e) for e in errors]
    detail = "; ".join(sentence for _, sentence in items) or "The request is invalid."
    return problem_response(
        Problem(
            422,
            detail,
            type=PROBLEM_BASE + "validation-error",
            title="Invalid request",
            errors=[{"field": f, "message": s} for f, s in items],
        )
    )


async def _problem_handler(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, Problem)
    return problem_response(exc)


_STARLETTE_MESSAGES = {
    404: "Nothing is served at {path}.",
    405: "{method} is not allowed on {path}.",
}


async def _http_handler(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, StarletteHTTPException)
    template = _STARLETTE_MESSAGES.get(exc.status_code)
    detail = (
        template.format(path=request.url.path, method=request.method)
        if template and exc.detail == HTTPStatus(exc.status_code).phrase
        else str(exc.detail)
    )
    headers = dict(exc.headers) if exc.headers else None
    return problem_response(Problem(exc.status_code, detail, headers=headers))


async def _integrity_handler(request: Request, exc: Exception) -> JSONResponse:
    logger.warning("integrity error on %s %s: %s", request.method, request.url.path, exc)
    return problem_response(
        Problem(
            409,
            "The change conflicts with data already stored (a duplicate, or a reference to "
            "something that no longer exists); reload and try again.",
        )
    )


async def _unexpected_handler(request: Request, exc: Exception) -> JSONResponse:
    logger.exception("unhandled error on %s %s", request.method, request.url.path)
    return problem_response(
        Problem(500, "The server failed to answer this request; the error has been logged.")
    )


def install_error_handlers(app: FastAPI) -> None:
    """Register the problem+json handlers on ``app``."""
    app.add_exception_handler(Problem, _problem_handler)
    app.add_exception_handler(RequestValidationError, _validation_handler)
    app.add_exception_handler(StarletteHTTPException, _http_handler)
    app.add_exception_handler(IntegrityError, _integrity_handler)
    app.add_exception_handler(Exception, _unexpected_handler)
