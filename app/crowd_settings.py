"""Configuration of the crowd side: sessions, assignment policy, seeds, marketplaces.

Read from the environment with the same ``ROBOBARISTA_`` prefix as :mod:`app.core.settings`
(``ROBOBARISTA_CROWD_SESSION_SIZE=10`` ...). Kept apart from the core settings so that the crowd
service owns its knobs; a web app may carry its own instance on ``app.state.crowd_settings``
(tests do), otherwise :func:`get_crowd_settings` reads the environment once.

The policy figures follow the paper's collection protocol (Section "Robobarista Dataset"): a
session of 10 assignments, each an object with its manual, after a short instructional video
(here a guided walkthrough) and a tutorial task.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

_REPO = Path(__file__).resolve().parents[1]

#: Prolific's completion endpoint; ``{code}`` is replaced by the study's completion code.
PROLIFIC_COMPLETE_URL = "https://app.prolific.com/submissions/complete?cc={code}"


class CrowdSettings(BaseSettings):
    """Crowd-side configuration; environment names are ``ROBOBARISTA_<NAME>``."""

    model_config = SettingsConfigDict(
        env_prefix="ROBOBARISTA_", env_file=None, extra="ignore", frozen=True
    )

    crowd_session_size: int = Field(
        10, ge=1, le=100, description="Assignments (object + manual) per worker session."
    )
    crowd_target_per_task: int = Field(
        5,
        ge=1,
        description="Good crowd demonstrations wanted per instruction; once a task has this "
        "many (counting open reservations) it is no longer handed out.",
    )
    crowd_session_ttl_hours: float = Field(
        24.0,
        gt=0,
        description="An unfinished session older than this stops reserving its tasks.",
    )
    crowd_tutorial_object: str | None = Field(
        None,
        description="Name of the object used for the tutorial task; default: the object "
        "with the smallest id that has a manual.",
    )
    crowd_webclient_dist: Path = Field(
        _REPO / "webclient" / "dist", description="The built editor bundle served at /editor/."
    )
    prolific_completion_url: str = Field(
        PROLIFIC_COMPLETE_URL,
        description="Where a finished Prolific worker is sent; `{code}` is the completion code.",
    )
    prolific_completion_code: str | None = Field(
        None,
        description="The study's completion code as configured on Prolific. Unset: a code "
        "derived from SECRET_KEY and the STUDY_ID (shown on the landing page's study help).",
    )
    mturk_submit_hosts: tuple[str, ...] = Field(
        ("www.mturk.com", "workersandbox.mturk.com"),
        description="Hosts accepted in `turkSubmitTo` (JSON list in the environment). An "
        "empty list accepts any https host (MTurk-compatible marketplaces).",
    )
    seed_checkpoint: Path | None = Field(
        None,
        description="A published model checkpoint directory; when set and loadable, editor "
        "seeds are the model's suggestion instead of a transferred demonstration.",
    )


@lru_cache(maxsize=1)
def get_crowd_settings() -> CrowdSettings:
    """The process-wide crowd settings read from the environment (cached)."""
    return CrowdSettings.model_validate({})
