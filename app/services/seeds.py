"""The editor's starting trajectory for an instruction (paper, "Robobarista: crowd-sourcing
platform": "we provide a trajectory that the system has already seen for another object as the
initial starting trajectory to edit", never from another fold).

Policy, in order:

1. **Model** (``kind: "model"``): when ``ROBOBARISTA_SEED_CHECKPOINT`` names a loadable
   checkpoint, its suggestion for (part cloud, instruction). Beyond the paper (DESIGN.md).
2. **Transfer** (``kind: "transfer"``): a random good demonstration (status accepted or pending,
   any source but ``seed``) of one of the :data:`TOP_K` instructions most similar to this one,
   taken from ANOTHER object of the SAME fold, never from the object itself, so that the
   5-fold cross-validation of the paper stays clean and the worker never starts from an answer
   for the very object in front of them. Similarity is the cosine of the binary bag-of-words
   vectors (the tokenizer of :mod:`ml.features`: lower case, English stop words removed).
   Ties at the K-th place are kept, and an instruction with no word in common still qualifies
   when nothing better exists.
3. **Default** (``kind: "default"``): a plain approach-grasp-retreat above the part-frame
   origin, when the fold has no other object with a demonstration.

Transfer through the part frames: a demonstration is stored in the frame of ITS part
(DESIGN.md, "Trajectory array"), so putting it on the target is ``to_world(tau, target frame)``
of the same part-frame numbers: in part coordinates the transfer is the identity, and the wire
waypoints are sent unchanged; the browser maps them to world with the target part's frame.

The choice is deterministic for a key (``assignment:instruction``) and remembered in the
session (app/services/crowd_session.py), so a reload shows the same seed.
"""

from __future__ import annotations

import hashlib
import random
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal, Protocol

import numpy as np
from sqlalchemy import select
from sqlalchemy.orm import Session, attributes

from app.models import CrowdSession, Demonstration, Instruction, Manual, Object
from app.services.assignment import GOOD_STATUSES
from app.services.waypoints import named_from_rows
from ml.features import Vocabulary

TOP_K = 3
SeedKind = Literal["transfer", "model", "default"]


@dataclass(frozen=True)
class Seed:
    """A seed trajectory (wire form, part frame) and where it came from."""

    waypoints: list[dict[str, Any]]
    kind: SeedKind
    demonstration_id: int | None = None
    object_name: str | None = None

    def as_json(self) -> dict[str, Any]:
        return {
            "waypoints": self.waypoints,
            "source": {
                "kind": self.kind,
                "demonstration_id": self.demonstration_id,
                "object_name": self.object_name,
            },
        }

    @classmethod
    def from_json(cls, doc: dict[str, Any]) -> Seed:
        src = doc["source"]
        return cls(doc["waypoints"], src["kind"], src["demonstration_id"], src["object_name"])


@dataclass(frozen=True)
class Candidate:
    """A demonstration that may seed: its id, instruction text, object, fold, rows."""

    demonstration_id: int
    instruction_id: int
    text: str
    object_id: int
    object_name: str
    fold: int
    waypoints: list[Any]


def similarities(text: str, others: Sequence[str]) -> np.ndarray:
    """Cosine similarity of binary bag-of-words vectors: ``(len(others),)`` in [0, 1]."""
    if not others:
        return np.zeros(0)
    try:
        vocab = Vocabulary.fit([text, *others])
    except ValueError:  # nothing but stop words anywhere
        return np.zeros(len(others))
    vecs = vocab.transform([text, *others]).astype(np.float64)
    norms = np.linalg.norm(vecs, axis=1)
    norms[norms == 0] = 1.0
    unit = vecs / norms[:, None]
    return np.asarray(unit[1:] @ unit[0])


def rng_for(key: str) -> random.Random:
    """A random generator seeded by ``key`` (stable across processes, unlike ``hash``)."""
    return random.Random(int.from_bytes(hashlib.sha256(key.encode()).digest()[:8], "big"))


def pick_transfer(
    text: str,
    *,
    object_id: int,
    fold: int,
    candidates: Sequence[Candidate],
    rng: random.Random,
) -> Candidate | None:
    """The transfer policy over ``candidates`` (pure): same fold, other object, top-K similar."""
    pool = [c for c in candidates if c.fold == fold and c.object_id != object_id]
    if not pool:
        return None
    by_instruction: dict[int, list[Candidate]] = {}
    for c in pool:
        by_instruction.setdefault(c.instruction_id, []).append(c)
    ids = sorted(by_instruction)
    sims = similarities(text, [by_instruction[i][0].text for i in ids])
    order = np.argsort(-sims, kind="stable")
    cutoff = sims[order[min(TOP_K, len(order)) - 1]]
    chosen = [ids[k] for k in order if sims[k] >= cutoff]
    demos = [c for i in chosen for c in sorted(by_instruction[i], key=lambda c: c.demonstration_id)]
    return rng.choice(demos)


def candidates_for(db: Session, *, fold: int, exclude_object: int) -> list[Candidate]:
    """Good demonstrations of the other objects of ``fold`` (the transfer pool)."""
    rows = db.execute(
        select(Demonstration, Instruction.text, Object.id, Object.name, Object.fold)
        .join(Instruction, Instruction.id == Demonstration.instruction_id)
        .join(Manual, Manual.id == Instruction.manual_id)
        .join(Object, Object.id == Manual.object_id)
        .where(
            Object.fold == fold,
            Object.id != exclude_object,
            Demonstration.status.in_(GOOD_STATUSES),
            Demonstration.source != "seed",
        )
        .order_by(Demonstration.id)
    ).all()
    return [
        Candidate(d.id, d.instruction_id, text, oid, oname, ofold, d.waypoints)
        for d, text, oid, oname, ofold in rows
    ]


def default_seed() -> list[dict[str, Any]]:
    """Approach from 15 cm above the part-frame origin, grasp, lift, release, retreat."""
    down = [1.0, 0.0, 0.0, 0.0]  # gripper pointing down the part frame's -z
    poses = [
        ("open", [0.0, 0.0, 0.15]),
        ("open", [0.0, 0.0, 0.04]),
        ("closed", [0.0, 0.0, 0.0]),
        ("closed", [0.0, 0.0, 0.04]),
        ("open", [0.0, 0.0, 0.15]),
    ]
    return [{"gripper": g, "t": t, "q": list(down)} for g, t in poses]


def seed_for(
    db: Session, *, instruction: Instruction, key: str, model: ModelSeeder | None = None
) -> Seed:
    """The seed for ``instruction`` by the policy above; ``key`` fixes the random choice."""
    obj: Object = instruction.manual.object
    if model is not None:
        suggestion = model.suggest(db, instruction)
        if suggestion is not None:
            return suggestion
    pick = pick_transfer(
        instruction.text,
        object_id=obj.id,
        fold=obj.fold,
        candidates=candidates_for(db, fold=obj.fold, exclude_object=obj.id),
        rng=rng_for(key),
    )
    if pick is None:
        return Seed(default_seed(), "default")
    return Seed(
        named_from_rows(pick.waypoints), "transfer", pick.demonstration_id, pick.object_name
    )


class ModelSeeder(Protocol):
    """Suggestions of a trained model (what :func:`seed_for` asks first).

    ``suggest`` returns None when the model has nothing for this instruction, and the transfer
    policy takes over.
    """

    def suggest(self, db: Session, instruction: Instruction) -> Seed | None: ...


def issued_seed(
    db: Session,
    row: CrowdSession,
    *,
    slot: str,
    instruction: Instruction,
    model: ModelSeeder | None = None,
) -> Seed:
    """The seed of ``slot`` (``a<assignment>:i<instruction>`` or ``tutorial:i<instruction>``)
    for this session: chosen once by :func:`seed_for`, then remembered in the session's meta so
    that reloads, the tutorial check and the submission's provenance all see the same one."""
    seeds: dict[str, Any] = dict(row.meta.get("seeds", {}))
    if slot in seeds:
        return Seed.from_json(seeds[slot])
    seed = seed_for(db, instruction=instruction, key=f"{row.id}:{slot}", model=model)
    seeds[slot] = seed.as_json()
    row.meta = {**row.meta, "seeds": seeds}
    attributes.flag_modified(row, "meta")
    db.flush()
    return seed


def remembered_seed(row: CrowdSession, slot: str) -> dict[str, Any] | None:
    """The seed document issued for ``slot``, or None if the editor never asked for one."""
    doc = row.meta.get("seeds", {}).get(slot)
    return dict(doc) if doc else None
