"""Expert and crowd demonstrations of the built instructions (docs/synthetic.md "Crowd
demonstrations"): one expert each, 3-8 crowd ones from a worker pool, an exact share of them
noisy, every trajectory expressed in the part frame computed from the scanned cloud."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta

import numpy as np

from ml import trajectory
from ml.dataset import DemonstrationRec
from ml.synthetic import crowd, motions
from ml.synthetic.built import BuiltInstruction, BuiltObject, BuiltPart
from ml.synthetic.config import SyntheticConfig

_EPOCH = datetime(2026, 1, 5, 9, 0, 0, tzinfo=UTC)


def _to_part(world: np.ndarray, part: BuiltPart) -> np.ndarray:
    local = trajectory.to_part(world, part.frame_origin, part.frame_q)
    local[:, 1:4] = np.round(local[:, 1:4], 6)  # micrometres: shorter files, nothing lost
    return local


def _crowd_counts(n: int, config: SyntheticConfig, rng: np.random.Generator) -> list[int]:
    lo, hi = config.crowd_per_instruction
    counts = [int(c) for c in rng.integers(lo, hi + 1, size=n)]
    if config.n_crowd is None:
        return counts
    if not lo * n <= config.n_crowd <= hi * n:
        raise ValueError(f"n_crowd={config.n_crowd} does not fit {n} instructions x {lo}..{hi}")
    while sum(counts) < config.n_crowd:
        i = int(rng.choice([k for k in range(n) if counts[k] < hi]))
        counts[i] += 1
    while sum(counts) > config.n_crowd:
        i = int(rng.choice([k for k in range(n) if counts[k] > lo]))
        counts[i] -= 1
    return counts


def make_demonstrations(
    instructions: list[BuiltInstruction], objects: list[BuiltObject], config: SyntheticConfig
) -> list[DemonstrationRec]:
    rng = np.random.default_rng([config.seed, 2])
    counts = _crowd_counts(len(instructions), config, rng)
    total = sum(counts)
    n_workers = config.n_workers or max(3, round(total / 17))
    propensity = rng.beta(1.0, 2.2, size=n_workers)  # how careless each worker is
    activity = rng.lognormal(0.0, 0.7, size=n_workers)
    workers = rng.choice(n_workers, size=total, p=activity / activity.sum())
    n_noisy = round(config.noise_fraction * total)
    noisy = np.zeros(total, dtype=bool)
    if n_noisy:
        weight = propensity[workers] + 0.02
        noisy[rng.choice(total, size=n_noisy, replace=False, p=weight / weight.sum())] = True
    experts = [_to_part(motions.build(ins.task, motions.EXPERT), ins.part) for ins in instructions]
    folds_of = [objects[ins.object_index].rec.fold for ins in instructions]
    demos: list[DemonstrationRec] = []
    clock = 0
    c = 0

    def stamp() -> str:
        nonlocal clock
        clock += 1
        return (_EPOCH + timedelta(seconds=53 * clock)).strftime("%Y-%m-%dT%H:%M:%SZ")

    for i, ins in enumerate(instructions):
        demos.append(
            DemonstrationRec(
                id=f"d{len(demos) + 1:06d}",
                instruction=ins.rec.id,
                source="expert",
                worker=None,
                status="accepted",
                created=stamp(),
                waypoints=experts[i],
                meta={"noise": None, "task": _task_key(ins)},
            )
        )
        for _ in range(counts[i]):
            kind = str(rng.choice(crowd.NOISE_KINDS, p=crowd.NOISE_WEIGHTS)) if noisy[c] else None
            meta: dict[str, object] = {"noise": kind, "task": _task_key(ins)}
            if kind is None:
                world = motions.build(ins.task, crowd.good_style(rng), rng)
                waypoints = _to_part(world, ins.part)
            elif kind == "seed_unedited":
                j = _seed_source(i, instructions, folds_of, rng)
                waypoints = experts[j].copy()
                meta["seed_from"] = instructions[j].rec.id
            elif kind == "random_waypoints":
                waypoints = trajectory.validate(motions.random_waypoints(np.zeros(3), rng))
            else:
                world = motions.build(ins.task, crowd.noisy_style(kind, ins.task, rng), rng)
                waypoints = _to_part(world, ins.part)
            demos.append(
                DemonstrationRec(
                    id=f"d{len(demos) + 1:06d}",
                    instruction=ins.rec.id,
                    source="crowd",
                    worker=f"w{int(workers[c]) + 1:03d}",
                    status="accepted",
                    created=stamp(),
                    waypoints=waypoints,
                    meta=meta,
                )
            )
            c += 1
    return demos


def _task_key(ins: BuiltInstruction) -> str:
    """``family/variant/action``: what the instruction asks for (e.g. ``knob/top/cw``)."""
    shape = ins.part.shape
    return f"{shape.family}/{shape.variant}/{shape.actions[ins.action_index].key}"


def _seed_source(
    i: int, instructions: list[BuiltInstruction], folds_of: list[int], rng: np.random.Generator
) -> int:
    """A seed comes from another object in the same fold (the paper never seeds across folds
    so that cross-validation stays valid), or from any other object if the fold has none."""
    me = instructions[i]
    same_fold = [
        j
        for j, other in enumerate(instructions)
        if other.object_index != me.object_index and folds_of[j] == folds_of[i]
    ]
    pool = same_fold or [j for j, o in enumerate(instructions) if o.object_index != me.object_index]
    pool = pool or [j for j in range(len(instructions)) if j != i] or [i]
    return int(pool[int(rng.integers(len(pool)))])
