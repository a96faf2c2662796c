"""Instructions and manuals of the built objects: which (part, action) pairs become steps, how
steps group into manuals, and each step's world-frame task (docs/synthetic.md "Language")."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from ml.dataset import InstructionRec
from ml.synthetic import manuals, motions
from ml.synthetic.built import BuiltInstruction, BuiltObject, BuiltPart
from ml.synthetic.config import SyntheticConfig
from ml.synthetic.geometry import unit
from ml.synthetic.shapes import HOLD


def task_of(part: BuiltPart, action_index: int) -> motions.Task:
    shape, mount = part.shape, part.mount
    action = shape.actions[action_index]
    point = (
        action.target if action.program == HOLD and action.target is not None else shape.grasp.point
    )
    approach = unit(mount.vector(shape.grasp.approach))
    fingers = unit(mount.vector(shape.grasp.fingers))
    if shape.roll_free:  # symmetric part: roll the hand to the part frame's x (or y)
        frame = Rotation.from_quat(part.frame_q).as_matrix()
        x = frame[:, 0] if abs(frame[:, 0] @ approach) < 0.9 else frame[:, 1]
        fingers = unit(x - (x @ approach) * approach)
    return motions.Task(
        program=action.program,
        joint=shape.joint.transformed(mount),
        amount=action.amount,
        point=mount.point(point),
        approach=approach,
        fingers=fingers,
        up=np.array([0.0, 0.0, 1.0]),
        side=unit(mount.vector(np.array([1.0, 0.0, 0.0]))),
    )


def make_instructions(
    objects: list[BuiltObject], config: SyntheticConfig, rng: np.random.Generator
) -> list[BuiltInstruction]:
    # Which (part, action) pairs become instructions.
    pairs: list[tuple[int, BuiltPart, int]] = []
    for oi, o in enumerate(objects):
        for p in o.parts:
            n_actions = len(p.shape.actions)  # the first action is the usual one (flush down)
            first = rng.random() < 0.7 or n_actions == 1
            pairs.append((oi, p, 0 if first else int(rng.integers(1, n_actions))))
    if config.n_instructions is None:
        extra = [
            (oi, p, a)
            for oi, p, a in pairs
            if len(p.shape.actions) > 1 and rng.random() < config.second_instruction
        ]
        pairs += [(oi, p, 1 - a) for oi, p, a in extra]
    else:
        target = config.n_instructions
        if target < len(objects):
            raise ValueError("n_instructions must be at least n_objects")
        while len(pairs) > target:  # drop instructions of parts on objects with several
            counts: dict[int, int] = {}
            for oi, _, _ in pairs:
                counts[oi] = counts.get(oi, 0) + 1
            victims = [k for k, (oi, _, _) in enumerate(pairs) if counts[oi] > 1]
            pairs.pop(int(rng.choice(victims)))
        base = list(pairs)
        while len(pairs) < target:
            multi = [(oi, p, a) for oi, p, a in base if len(p.shape.actions) > 1]
            oi, p, a = (multi or base)[int(rng.integers(len(multi or base)))]
            pairs.append((oi, p, (a + 1) % len(p.shape.actions)))
    by_object: dict[int, list[tuple[BuiltPart, int]]] = {}
    for oi, p, a in pairs:
        by_object.setdefault(oi, []).append((p, a))
    out: list[BuiltInstruction] = []
    for oi, o in enumerate(objects):
        items = by_object.get(oi, [])
        items.sort(key=lambda pa: (int(pa[0].rec.id.rsplit("p", 1)[1]), pa[1]))
        order = rng.permutation(len(items))
        items = [items[int(j)] for j in order]
        used: set[str] = set()
        m = 0
        pos = 0
        while pos < len(items):
            size = int(rng.choice([1, 2, 3], p=[0.3, 0.4, 0.3]))
            chunk = items[pos : pos + size]
            pos += size
            m += 1
            title = manuals.manual_title(o.category.manuals, used, rng)
            used.add(title)
            for step, (p, a) in enumerate(chunk, start=1):
                action = p.shape.actions[a]
                text = manuals.instruction_text(
                    p.shape.family,
                    p.shape.variant,
                    action.key,
                    p.rec.name,
                    p.slot.purposes.get(action.key, ()),
                    rng,
                )
                rec = InstructionRec(
                    id=f"{o.rec.id}/m{m}/s{step}",
                    object=o.rec.id,
                    manual=f"{o.rec.id}/m{m}",
                    manual_title=title,
                    step=step,
                    text=text,
                    part=p.rec.id,
                )
                out.append(BuiltInstruction(rec, p, a, task_of(p, a), oi))
    return out
