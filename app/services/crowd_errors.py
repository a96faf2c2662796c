"""Errors the crowd services raise, each with the HTTP status and title it maps to.

Services stay free of FastAPI; the crowd router (app/api/crowd.py) turns a :class:`CrowdError`
into an ``application/problem+json`` response ``{type, title, status, detail}`` and the pages
router into an HTML page with the same message. ``detail`` is written for the worker or the
integrator reading it, never a stack trace.
"""

from __future__ import annotations

from typing import Any


class CrowdError(Exception):
    """Base: ``status`` and ``title`` per subclass, ``detail`` per occurrence."""

    status = 400
    title = "Bad request"
    slug = "bad-request"

    def __init__(self, detail: str, **extra: Any) -> None:
        super().__init__(detail)
        self.detail = detail
        #: Extra members of the problem document (e.g. ``rev`` of a conflicting draft).
        self.extra = extra


class Unauthorized(CrowdError):
    status = 401
    title = "Session token missing or not valid"
    slug = "unauthorized"


class Forbidden(CrowdError):
    status = 403
    title = "Not allowed"
    slug = "forbidden"


class PreviewOnly(Forbidden):
    title = "Preview mode"
    slug = "preview"


class NotFound(CrowdError):
    status = 404
    title = "Not found"
    slug = "not-found"


class Conflict(CrowdError):
    status = 409
    title = "Conflict"
    slug = "conflict"


class Gone(CrowdError):
    status = 410
    title = "No longer available"
    slug = "gone"


class Invalid(CrowdError):
    status = 422
    title = "Invalid input"
    slug = "invalid"


class NoWork(CrowdError):
    status = 503
    title = "No tasks available"
    slug = "no-work"
