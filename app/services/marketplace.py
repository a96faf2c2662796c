"""How workers arrive from a marketplace and how they are sent back when done.

Three entries (DESIGN.md, "Crowd marketplaces"), all through ``GET /start``:

* **Prolific**: ``PROLIFIC_PID`` (the participant), ``STUDY_ID``, ``SESSION_ID`` (one attempt).
  At the end the worker is redirected to Prolific's completion URL with the study's code.
* **MTurk ExternalQuestion** (and MTurk-compatible marketplaces): ``assignmentId``, ``hitId``,
  ``workerId``, ``turkSubmitTo``. ``assignmentId=ASSIGNMENT_ID_NOT_AVAILABLE`` is the preview a
  worker sees before accepting the HIT: the task is shown, nothing can be submitted, and there is
  no ``workerId``. At the end the page POSTs a form to ``turkSubmitTo + /mturk/externalSubmit``
  carrying ``assignmentId`` and at least one answer field (MTurk refuses a form with only the id).
* **Invite link**: ``?invite=CODE`` for a lab's own participants; the code shown at the end is
  the proof of completion.

Everything here is pure: parsing a query string into an :class:`Entry` and computing the
completion hand-off. Database work (workers, sessions, invites) lives in the session service.
"""

from __future__ import annotations

import hashlib
import hmac
import re
import secrets
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal
from urllib.parse import quote, urlsplit

Platform = Literal["prolific", "mturk", "invite"]

#: What MTurk sends as ``assignmentId`` while a worker previews a HIT.
MTURK_PREVIEW_ASSIGNMENT = "ASSIGNMENT_ID_NOT_AVAILABLE"
MTURK_SUBMIT_PATH = "/mturk/externalSubmit"

PROLIFIC_KEYS = ("PROLIFIC_PID", "STUDY_ID", "SESSION_ID")
MTURK_KEYS = ("assignmentId", "hitId", "workerId", "turkSubmitTo")

# Marketplace ids are opaque; Prolific's are 24 hex digits, MTurk's up to ~30 upper-case
# alphanumerics. Accept a generous, safe alphabet and bound the length.
_ID = re.compile(r"^[A-Za-z0-9_.:-]{1,128}$")
_INVITE = re.compile(r"^[A-Za-z0-9_-]{6,64}$")


class MarketplaceError(ValueError):
    """Entry parameters that do not describe one valid marketplace entry (message for people)."""


@dataclass(frozen=True)
class Entry:
    """A parsed ``/start`` request.

    ``worker_id`` is the marketplace's id of the person (None only for an MTurk preview);
    ``study`` groups attempts (Prolific STUDY_ID, MTurk hitId, invite code); ``attempt`` is the
    marketplace's id of this attempt (Prolific SESSION_ID, MTurk assignmentId; for an invite the
    code itself), so that re-opening the same link resumes the same crowd session.
    """

    platform: Platform
    worker_id: str | None
    study: str
    attempt: str
    preview: bool = False
    submit_to: str | None = None


@dataclass(frozen=True)
class Completion:
    """How the finished worker is handed back (the ``completion`` object of the session JSON)."""

    kind: Platform
    redirect_url: str | None
    form: dict[str, Any] | None
    code: str | None

    def as_json(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "redirect_url": self.redirect_url,
            "form": self.form,
            "code": self.code,
        }


def _single(params: Mapping[str, str | Sequence[str]], key: str) -> str | None:
    value = params.get(key)
    if value is None:
        return None
    if not isinstance(value, str):
        values = list(value)
        if len(values) != 1:
            raise MarketplaceError(f"parameter {key} is given {len(values)} times")
        value = values[0]
    value = value.strip()
    return value or None


def _check_id(key: str, value: str | None) -> str:
    if value is None:
        raise MarketplaceError(f"parameter {key} is missing")
    if not _ID.match(value):
        raise MarketplaceError(
            f"parameter {key} is not a valid id (letters, digits, _ . : - ; at most 128)"
        )
    return value


def check_submit_to(url: str, *, allowed_hosts: Sequence[str]) -> str:
    """Validate MTurk's ``turkSubmitTo`` (a base URL such as https://www.mturk.com).

    Only https (http for localhost, which test marketplaces use) with no query or fragment, and,
    when ``allowed_hosts`` is not empty, one of those hosts: the completion form posts the
    worker's browser there, so an arbitrary URL would be an open redirect.
    """
    parts = urlsplit(url)
    host = (parts.hostname or "").lower()
    local = host in ("localhost", "127.0.0.1")
    if parts.scheme not in ("https", "http") or not host:
        raise MarketplaceError("parameter turkSubmitTo must be an absolute https URL")
    if parts.scheme == "http" and not local:
        raise MarketplaceError("parameter turkSubmitTo must use https")
    if parts.query or parts.fragment or parts.username or parts.password:
        raise MarketplaceError("parameter turkSubmitTo must be a plain base URL")
    if allowed_hosts and host not in {h.lower() for h in allowed_hosts} and not local:
        raise MarketplaceError(
            f"parameter turkSubmitTo names host {host!r}, which is not an accepted "
            f"marketplace ({', '.join(allowed_hosts)})"
        )
    return url.rstrip("/")


def parse_entry(
    params: Mapping[str, str | Sequence[str]], *, mturk_submit_hosts: Sequence[str] = ()
) -> Entry:
    """The marketplace entry a ``/start`` query string describes.

    Exactly one of the three families of parameters must be present; a mix (say PROLIFIC_PID and
    workerId) is refused rather than guessed. Raises :class:`MarketplaceError`.
    """
    has_prolific = any(_single(params, k) for k in PROLIFIC_KEYS)
    has_mturk = any(_single(params, k) for k in MTURK_KEYS)
    has_invite = _single(params, "invite") is not None
    families = [
        n
        for n, f in (("Prolific", has_prolific), ("MTurk", has_mturk), ("invite", has_invite))
        if f
    ]
    if not families:
        raise MarketplaceError(
            "this link carries no marketplace parameters: open the task from Prolific "
            "(PROLIFIC_PID, STUDY_ID, SESSION_ID), from an MTurk HIT (assignmentId, hitId, "
            "workerId, turkSubmitTo) or with an invite link (?invite=CODE)"
        )
    if len(families) > 1:
        raise MarketplaceError(
            f"this link mixes the parameters of {' and '.join(families)}; use one marketplace"
        )
    if has_prolific:
        return Entry(
            platform="prolific",
            worker_id=_check_id("PROLIFIC_PID", _single(params, "PROLIFIC_PID")),
            study=_check_id("STUDY_ID", _single(params, "STUDY_ID")),
            attempt=_check_id("SESSION_ID", _single(params, "SESSION_ID")),
        )
    if has_mturk:
        assignment = _check_id("assignmentId", _single(params, "assignmentId"))
        hit = _check_id("hitId", _single(params, "hitId"))
        raw_submit = _single(params, "turkSubmitTo")
        submit_to = (
            check_submit_to(raw_submit, allowed_hosts=mturk_submit_hosts) if raw_submit else None
        )
        if assignment == MTURK_PREVIEW_ASSIGNMENT:
            return Entry(
                platform="mturk",
                worker_id=None,
                study=hit,
                attempt=assignment,
                preview=True,
                submit_to=submit_to,
            )
        if submit_to is None:
            raise MarketplaceError("parameter turkSubmitTo is missing")
        return Entry(
            platform="mturk",
            worker_id=_check_id("workerId", _single(params, "workerId")),
            study=hit,
            attempt=assignment,
            submit_to=submit_to,
        )
    code = _single(params, "invite") or ""
    if not _INVITE.match(code):
        raise MarketplaceError("this invite code is malformed (6 to 64 letters, digits, _ or -)")
    return Entry(platform="invite", worker_id=None, study=code, attempt=code)


def new_invite_code() -> str:
    """A fresh unguessable invite code (16 URL-safe characters, ~96 bits)."""
    return secrets.token_urlsafe(12)


def derived_code(secret_key: str, *parts: str, length: int = 10) -> str:
    """A stable completion code from the service secret: upper-case base-32, ``length`` chars.

    Used for Prolific studies without a configured code (derived from the STUDY_ID, so one code
    per study, as Prolific expects) and for the per-session codes of invites and MTurk.
    """
    mac = hmac.new(secret_key.encode(), "\x1f".join(parts).encode(), hashlib.sha256).digest()
    alphabet = "ABCDEFGHJKLMNPQRSTUVWXYZ23456789"
    return "".join(alphabet[b % len(alphabet)] for b in mac[:length])


def completion_for(
    *,
    platform: Platform,
    code: str,
    attempt: str,
    submit_to: str | None,
    prolific_url: str,
) -> Completion:
    """The hand-off of a finished session.

    Prolific: ``redirect_url`` is ``prolific_url`` with ``{code}`` filled in. MTurk: a form
    (``action`` = ``turkSubmitTo`` + ``/mturk/externalSubmit``; ``fields`` = ``assignmentId``
    and the completion code) for the page to POST. Invite: only the code.
    """
    if platform == "prolific":
        return Completion("prolific", prolific_url.replace("{code}", quote(code)), None, code)
    if platform == "mturk":
        if submit_to is None:
            raise MarketplaceError("this MTurk session has no turkSubmitTo to report to")
        form = {
            "action": submit_to + MTURK_SUBMIT_PATH,
            "method": "POST",
            "fields": {"assignmentId": attempt, "completion_code": code},
        }
        return Completion("mturk", None, form, code)
    return Completion("invite", None, None, code)
