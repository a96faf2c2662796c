"""Editor seeds from a trained model, once one is serving (DESIGN.md, "Beyond the paper").

``ROBOBARISTA_SEED_CHECKPOINT`` names a checkpoint directory published by ``robobarista train``
(ml/checkpoint.py). The first seed request loads it once per app (kept on ``app.state``); a seed
is then the model's answer for (part cloud, instruction), paper Section "Inference":

    argmax_k  Phi_P,L(p, l) . library[k]

with ``p`` the part's two-scale occupancy grid in its part frame and ``l`` the instruction's
bag of words in the checkpoint's vocabulary (ml/features.py). The same rule as for transferred
seeds holds: only library trajectories of ANOTHER object of the SAME fold compete (looked up by
their dataset key, ``demonstrations.key``), so the worker is never handed a demonstration of the
object in front of them and the folds stay clean. The library trajectory is in its own part
frame, so, as for transfers, it is used unchanged in part coordinates; the seed is that
demonstration's own waypoints from the database (the checkpoint's resampled or smoothed copy
only if the row is gone), which a worker can edit like any transferred seed.

When the setting is unset, the checkpoint cannot be loaded, or no library entry qualifies,
seeds fall back to the transfer policy (app/services/seeds.py); a load failure is logged once.
"""

from __future__ import annotations

import logging
import threading
from pathlib import Path
from typing import Any

import numpy as np
from sqlalchemy import select
from sqlalchemy.orm import Session

from app.core import cloud_wire
from app.core.blobs import BlobStore
from app.crowd_settings import CrowdSettings
from app.models import Demonstration, Instruction, Manual, Object
from app.services.seeds import ModelSeeder, Seed
from app.services.waypoints import named_from_rows
from ml import features
from ml.checkpoint import load_checkpoint

logger = logging.getLogger("app.crowd.seeds")
_LOCK = threading.Lock()


class CheckpointSeeder:
    """Seeds from one loaded checkpoint (the :class:`~app.services.seeds.ModelSeeder` role)."""

    def __init__(self, path: Path, blobs: BlobStore) -> None:
        self.path = path
        self.blobs = blobs
        self.checkpoint = load_checkpoint(path)
        self.index = self.checkpoint.index()
        vocabulary = self.checkpoint.vocabulary()
        if vocabulary is None:
            raise ValueError(f"{path}: the checkpoint has no vocabulary")
        self.vocabulary = vocabulary
        if self.index.n_p != features.N_P or self.index.n_l != len(vocabulary.words):
            raise ValueError(f"{path}: the network's input sizes do not match its features")
        self.keys = [str(k) for k in self.checkpoint.demo_ids]

    def _allowed(self, db: Session, obj: Object) -> dict[int, tuple[int, str]]:
        """Library row -> (demonstration id, object name) for rows of other same-fold objects."""
        found = db.execute(
            select(Demonstration.key, Demonstration.id, Object.name)
            .join(Instruction, Instruction.id == Demonstration.instruction_id)
            .join(Manual, Manual.id == Instruction.manual_id)
            .join(Object, Object.id == Manual.object_id)
            .where(Demonstration.key.in_(self.keys), Object.fold == obj.fold, Object.id != obj.id)
        ).all()
        by_key = {key: (int(did), name) for key, did, name in found}
        return {k: by_key[key] for k, key in enumerate(self.keys) if key in by_key}

    def suggest(self, db: Session, instruction: Instruction) -> Seed | None:
        part = instruction.part
        if not self.blobs.exists(part.cloud_blob):
            return None
        allowed = self._allowed(db, instruction.manual.object)
        if not allowed:
            return None
        points, _colors = cloud_wire.decode(self.blobs.path(part.cloud_blob).read_bytes())
        p = features.part_occupancy(points, part.frame_origin, part.frame_q)
        lang = self.vocabulary.transform([instruction.text])
        x = self.index.embed_batch(p[None], lang)[0]  # (M,) h3 of the query
        rows = np.fromiter(allowed, dtype=np.int64)
        best = int(rows[np.argmax(self.index.library[rows] @ x)])
        demo_id, object_name = allowed[best]
        demo = db.get(Demonstration, demo_id)
        traj: Any = demo.waypoints if demo is not None else self.checkpoint.trajectories[best]
        return Seed(named_from_rows(traj), "model", demo_id, object_name)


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
