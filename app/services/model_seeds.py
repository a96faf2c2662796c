"""Editor seeds from a trained model, once one is serving (DESIGN.md, "Beyond the paper").

``ROBOBARISTA_SEED_CHECKPOINT`` names a published checkpoint directory. When it is set, the
first seed request loads it (once per app, kept on ``app.state``) and asks it for the
trajectory of (part, instruction); see :class:`CheckpointSeeder`. When it is unset, or the
checkpoint cannot be loaded or used, seeds fall back to the paper's transfer policy
(app/services/seeds.py) and the reason is logged once.
"""

from __future__ import annotations

import logging
import threading
from pathlib import Path
from typing import Any

from sqlalchemy.orm import Session

from app.core import cloud_wire
from app.core.blobs import BlobStore
from app.crowd_settings import CrowdSettings
from app.models import Instruction
from app.services.seeds import ModelSeeder, Seed

logger = logging.getLogger("app.crowd.seeds")
_LOCK = threading.Lock()


class CheckpointSeeder:
    """Seeds from a checkpoint directory through ``ml.checkpoint`` / ``ml.index``.

    Loading is delegated to :func:`ml.checkpoint.load` when that module exists; a checkpoint that
    does not expose ``suggest(points, text) -> (m, 8) array`` (part frame) is refused at load.
    """

    def __init__(self, path: Path, blobs: BlobStore) -> None:
        from ml import checkpoint  # type: ignore[attr-defined]  # D1's module, when present

        self.path = path
        self.blobs = blobs
        self.model: Any = checkpoint.load(path)
        if not callable(getattr(self.model, "suggest", None)):
            raise TypeError(f"checkpoint {path} has no suggest(points, text)")

    def suggest(self, db: Session, instruction: Instruction) -> Seed | None:
        import numpy as np

        from app.services.waypoints import named_from_rows

        key = instruction.part.cloud_blob
        if not self.blobs.exists(key):
            return None
        points, _colors = cloud_wire.decode(self.blobs.path(key).read_bytes())
        traj = np.asarray(self.model.suggest(points, instruction.text), dtype=np.float64)
        if traj.ndim != 2 or traj.shape[1] != 8 or len(traj) < 2:
            return None
        return Seed(named_from_rows(traj), "model", None, None)


def model_seeder(state: Any, cfg: CrowdSettings) -> ModelSeeder | None:
    """The app's model seeder, loaded on first use; None when none is configured or usable."""
    if cfg.seed_checkpoint is None:
        return None
    with _LOCK:
        cached = getattr(state, "crowd_model_seeder", None)
        if cached is not None:
            return cached if isinstance(cached, CheckpointSeeder) else None
        try:
            seeder: CheckpointSeeder | bool = CheckpointSeeder(cfg.seed_checkpoint, state.blobs)
        except Exception as exc:  # any failure: fall back to transfer seeds, say why once
            logger.warning("seed checkpoint %s not used: %s", cfg.seed_checkpoint, exc)
            seeder = False
        state.crowd_model_seeder = seeder
        return seeder if isinstance(seeder, CheckpointSeeder) else None
