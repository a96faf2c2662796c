"""Helpers for the crowd tests: a small task catalogue with chosen folds and texts, a crowd app.

``tasks_dataset`` builds an :class:`ml.dataset.Dataset` by hand (the tests must control folds,
instruction texts and demonstration counts exactly); ``load`` imports it through the real
importer; ``crowd_client`` is a TestClient over ``create_app`` with its own crowd settings.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from typing import Any

import numpy as np
from fastapi.testclient import TestClient

from app.core.blobs import BlobStore
from app.crowd_settings import CrowdSettings
from app.main import create_app
from app.services.dataset_io import import_all_or_nothing
from ml.dataset import (
    Cloud,
    Dataset,
    DemonstrationRec,
    InstructionRec,
    ObjectRec,
    PartRec,
)

TEXTS = (
    "Turn the knob clockwise to start",
    "Push down the lever to add hot water",
    "Pull the handle to open the door",
    "Press the button to pour",
)


def demo_rows(seed: int, m: int = 4) -> np.ndarray:
    """A plausible (m, 8) trajectory in the part frame: open approach, closed, open retreat."""
    rng = np.random.default_rng(seed)
    wp = np.zeros((m, 8))
    wp[:, 0] = [0] + [1] * (m - 2) + [0]
    wp[:, 1:4] = rng.uniform(-0.1, 0.1, size=(m, 3))
    wp[:, 7] = 1.0
    return wp


def tasks_dataset(
    folds: Sequence[int],
    *,
    texts: Sequence[Sequence[str]] | None = None,
    demos: dict[tuple[int, int], list[tuple[str, str]]] | None = None,
    points: int = 40,
) -> Dataset:
    """Objects ``obj{i}`` in ``folds[i]``, one manual each with the texts ``texts[i]`` (default:
    two of :data:`TEXTS`), each instruction on its own part; ``demos[(i, step)]`` lists
    ``(source, status)`` demonstrations to add for object i's instruction ``step`` (1-based)."""
    rng = np.random.default_rng(0)
    objects, parts, instructions, demonstrations = [], [], [], []
    clouds: dict[str, Cloud] = {}
    for i, fold in enumerate(folds):
        okey = f"obj{i}"
        steps = texts[i] if texts is not None else (TEXTS[i % 4], TEXTS[(i + 1) % 4])
        body = rng.uniform((-0.15, -0.15, 0.0), (0.15, 0.15, 0.45), size=(points, 3))
        scene_pts = [body]
        for j, text in enumerate(steps, start=1):
            pkey = f"{okey}/p{j}"
            pcloud = f"clouds/{okey}_p{j}.ply"
            origin = (0.12 * (j - 1) - 0.06, -0.16, 0.3)
            pts = np.asarray(origin) + rng.normal(size=(max(points // 4, 8), 3)) * 0.015
            scene_pts.append(pts)
            clouds[pcloud] = Cloud(
                pts.astype(np.float32),
                np.tile(np.array([[200, 60, 40]], dtype=np.uint8), (len(pts), 1)),
            )
            parts.append(PartRec(pkey, okey, f"part {j}", "knob", pcloud, origin, (0, 0, 0, 1)))
            ikey = f"{okey}/m/s{j}"
            instructions.append(InstructionRec(ikey, okey, f"{okey}/m", "Manual", j, text, pkey))
            for k, (source, status) in enumerate((demos or {}).get((i, j), [])):
                demonstrations.append(
                    DemonstrationRec(
                        f"d-{i}-{j}-{k}",
                        ikey,
                        source,
                        None,
                        status,
                        "2026-12-01T00:00:00Z",
                        demo_rows(1000 * i + 10 * j + k),
                    )
                )
        scene = f"clouds/{okey}.ply"
        allpts = np.concatenate(scene_pts).astype(np.float32)
        clouds[scene] = Cloud(allpts, rng.integers(90, 220, size=(len(allpts), 3), dtype=np.uint8))
        objects.append(ObjectRec(okey, f"machine {i}", "espresso_machine", fold, scene))
    return Dataset("crowd-tests", objects, parts, instructions, demonstrations, clouds)


def load(db: Any, ds: Dataset) -> None:
    """Import ``ds`` into the test database (blobs under the test's data dir)."""
    import_all_or_nothing(db.sessionmaker, ds, BlobStore(db.settings().blobs_dir))


def crowd_settings(**overrides: Any) -> CrowdSettings:
    values: dict[str, Any] = {"crowd_session_size": 2, "crowd_target_per_task": 3}
    values.update(overrides)
    return CrowdSettings.model_validate(values)


@contextmanager
def crowd_client(db: Any, **overrides: Any) -> Iterator[TestClient]:
    """A TestClient over the real app on ``db`` with crowd settings ``overrides``."""
    app = create_app(db.settings())
    app.state.crowd_settings = crowd_settings(**overrides)
    with TestClient(app) as client:
        yield client


def prolific(client: TestClient, pid: str, session: str = "S1", study: str = "STUDY") -> str:
    """Enter through a Prolific link; the session token from the 303."""
    r = client.get(
        "/start",
        params={"PROLIFIC_PID": pid, "STUDY_ID": study, "SESSION_ID": session},
        follow_redirects=False,
    )
    assert r.status_code == 303, r.text
    location = r.headers["location"]
    assert location.startswith("/editor/?session=")
    return location.split("session=", 1)[1]


def auth(token: str) -> dict[str, str]:
    return {"X-Session-Token": token}


def to_assignments(client: TestClient, token: str) -> dict[str, Any]:
    """Walkthrough + a passing tutorial; the session JSON at stage ``assignments``."""
    h = auth(token)
    assert client.post("/api/v1/crowd/session/walkthrough", headers=h).status_code == 200
    task = client.get("/api/v1/crowd/tutorial", headers=h).json()
    ins = task["instructions"][0]["id"]
    seed = task["seeds"][str(ins)]
    edited = [dict(w) for w in seed]
    first = edited[0]
    edited[0] = {
        **first,
        "t": [first["t"][0] + 0.03, first["t"][1], first["t"][2]],
        "gripper": "closed" if first["gripper"] == "open" else "open",
    }
    r = client.post(
        "/api/v1/crowd/session/tutorial",
        headers=h,
        json={"instruction_id": ins, "seed": seed, "waypoints": edited},
    )
    assert r.status_code == 200, r.text
    doc: dict[str, Any] = r.json()
    assert doc["stage"] == "assignments"
    return doc


def wire(rows: np.ndarray) -> list[dict[str, Any]]:
    names = ("open", "closed", "holding")
    return [
        {
            "gripper": names[int(r[0])],
            "t": [float(x) for x in r[1:4]],
            "q": [float(x) for x in r[4:8]],
        }
        for r in rows
    ]
