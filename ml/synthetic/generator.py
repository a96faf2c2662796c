"""Assemble a synthetic Robobarista dataset: objects, scanned clouds, part frames, manuals,
expert and crowd demonstrations (issue 2 item 7; docs/synthetic.md).

Pipeline per object: pick a category (objects.py), size and place its body (yawed 20-70
degrees so the front never faces a world axis, see docs/synthetic.md on the part frame), put
parts on its faces (shapes.py), scan body and parts like Kinect Fusion (scan.py), compute each
part's frame with ``ml.frames.part_frame`` from the *scanned* part cloud -- exactly what the
system computes for real data -- and express every trajectory, built in the world
(motions.py), in that frame with ``ml.trajectory.to_part``. Manuals (manuals.py) group the
object's instructions; crowd demonstrations (crowd.py) are good or noisy in the ways crowds
are.

Determinism: one seed fixes everything. Object ``i`` draws from
``default_rng([seed, 1, i])`` for geometry and names and ``default_rng([seed, 3, i])`` for
sensor noise, so its geometry does not depend on how many objects follow nor on the point
counts; the crowd draws from ``default_rng([seed, 2])``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from datetime import UTC, datetime, timedelta

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from ml import trajectory
from ml.dataset import (
    Articulation,
    Cloud,
    Dataset,
    DemonstrationRec,
    InstructionRec,
    ObjectRec,
    PartRec,
    canonical_quaternion,
)
from ml.frames import part_frame
from ml.synthetic import crowd, manuals, motions, scan
from ml.synthetic.geometry import Pose, rot_z, rotation_about, unit
from ml.synthetic.objects import BY_KEY, CATEGORIES, COVERAGE_FIRST, Category, Slot, face_frame
from ml.synthetic.shapes import HOLD, PartShape, build

GENERATOR_VERSION = "1"
_Y_UP = np.array([[1.0, 0, 0, 0], [0, 0, 1.0, 0], [0, -1.0, 0, 0], [0, 0, 0, 1.0]])
_EPOCH = datetime(2026, 1, 5, 9, 0, 0, tzinfo=UTC)


@dataclass(frozen=True)
class SyntheticConfig:
    """What :func:`generate` makes (counts, sizes in points, probabilities in 0..1)."""

    n_objects: int = 40
    seed: int = 0
    noise_fraction: float = 1 / 3  # share of crowd demonstrations that are noisy (exact)
    crowd_per_instruction: tuple[int, int] = (3, 8)  # inclusive range per instruction
    folds: int = 5  # cross-validation folds, split by object
    points_per_part: int = 800  # points of a medium part (~60 cm^2 of surface)
    scene_points: int = 40_000  # points of each object's scene cloud
    n_parts: int | None = None  # exact total of parts (default: random per category)
    n_instructions: int | None = None  # exact total of instructions
    n_crowd: int | None = None  # exact total of crowd demonstrations
    n_workers: int | None = None  # crowd workers (default: one per ~17 demonstrations)
    second_instruction: float = 0.15  # chance that a part gets a second, different action
    meshes: bool = True  # a .glb mesh for every articulated part

    def __post_init__(self) -> None:
        lo, hi = self.crowd_per_instruction
        if self.n_objects < 1:
            raise ValueError("n_objects must be >= 1")
        if not 0 <= lo <= hi:
            raise ValueError("crowd_per_instruction must be (lo, hi) with 0 <= lo <= hi")
        if not 0.0 <= self.noise_fraction <= 1.0:
            raise ValueError("noise_fraction must lie in 0..1")
        if self.folds < 1 or self.points_per_part < 20 or self.scene_points < 100:
            raise ValueError("folds >= 1, points_per_part >= 20 and scene_points >= 100")


@dataclass
class _Part:
    rec: PartRec
    shape: PartShape
    slot: Slot
    mount: Pose  # mount frame -> world
    cloud: Cloud  # the scanned part (world)
    frame_origin: np.ndarray
    frame_q: np.ndarray
    mesh_world: trimesh.Trimesh


@dataclass
class _Object:
    rec: ObjectRec
    category: Category
    cloud: Cloud | None = None  # scene cloud (world)
    parts: list[_Part] = field(default_factory=list)


@dataclass
class _Instruction:
    rec: InstructionRec
    part: _Part
    action_index: int
    task: motions.Task
    object_index: int


def generate(
    n_objects: int = 40,
    *,
    seed: int = 0,
    noise_fraction: float = 1 / 3,
    crowd_per_instruction: tuple[int, int] = (3, 8),
    folds: int = 5,
    points_per_part: int = 800,
    scene_points: int = 40_000,
    **options: object,
) -> Dataset:
    """Generate a synthetic dataset; see :class:`SyntheticConfig` for ``options``."""
    config = SyntheticConfig(
        n_objects=n_objects,
        seed=seed,
        noise_fraction=noise_fraction,
        crowd_per_instruction=tuple(crowd_per_instruction),  # type: ignore[arg-type]
        folds=folds,
        points_per_part=points_per_part,
        scene_points=scene_points,
        **options,  # type: ignore[arg-type]
    )
    return generate_from(config)


def paper_sized(seed: int = 0, **options: object) -> Dataset:
    """The paper's dataset size ("Robobarista Dataset"): 116 objects, 249 parts, 250
    instructions, 1,225 crowd demonstrations from 71 workers (a third noisy), plus one expert
    demonstration per instruction."""
    defaults: dict[str, object] = {
        "n_parts": 249,
        "n_instructions": 250,
        "n_crowd": 1225,
        "n_workers": 71,
    }
    defaults.update(options)
    return generate(116, seed=seed, **defaults)


def generate_from(config: SyntheticConfig) -> Dataset:
    """:func:`generate` with a ready :class:`SyntheticConfig`."""
    plan = np.random.default_rng([config.seed, 0])
    categories = _plan_categories(config.n_objects, plan)
    counts = _plan_part_counts(categories, config.n_parts, plan)
    objects = [_make_object(i, BY_KEY[key], counts[i], config) for i, key in enumerate(categories)]
    _assign_folds(objects, config.folds, plan)
    instructions = _make_instructions(objects, config, plan)
    ds = Dataset(
        name=f"synthetic-s{config.seed}-n{config.n_objects}",
        objects=[o.rec for o in objects],
        parts=[p.rec for o in objects for p in o.parts],
        instructions=[i.rec for i in instructions],
        demonstrations=[],
        clouds={},
        meshes={},
        generator=(
            f"ml.synthetic {GENERATOR_VERSION} seed={config.seed} n_objects={config.n_objects}"
        ),
    )
    for o in objects:
        assert o.cloud is not None
        ds.clouds[o.rec.cloud] = o.cloud
        for p in o.parts:
            ds.clouds[p.rec.cloud] = p.cloud
            if (
                config.meshes
                and p.rec.articulation is not None
                and p.rec.articulation.type != "fixed"
            ):
                mesh = p.mesh_world.copy()
                mesh.apply_transform(_Y_UP)
                p.rec.mesh = f"meshes/{_stem(p.rec.id)}.glb"
                ds.meshes[p.rec.mesh] = mesh.export(file_type="glb")
    ds.demonstrations = _make_demonstrations(instructions, objects, config)
    return ds


# ---------------------------------------------------------------------------------------------
# Planning.


def _plan_categories(n: int, rng: np.random.Generator) -> list[str]:
    """Coverage categories first (every family appears by object 10), then shuffled rounds."""
    first = list(COVERAGE_FIRST)
    rng.shuffle(first)
    order = first + [c.key for c in CATEGORIES if c.key not in COVERAGE_FIRST]
    out = order[:n]
    while len(out) < n:
        round_ = [c.key for c in CATEGORIES]
        rng.shuffle(round_)
        out.extend(round_[: n - len(out)])
    return out


def _capacity(cat: Category) -> int:
    return sum(s.repeat for s in cat.slots)


def _plan_part_counts(
    categories: list[str], total: int | None, rng: np.random.Generator
) -> list[int]:
    cats = [BY_KEY[k] for k in categories]
    counts = [int(rng.integers(c.parts[0], c.parts[1] + 1)) for c in cats]
    if total is None:
        return counts
    cap = [_capacity(c) for c in cats]
    if not len(cats) <= total <= sum(cap):
        raise ValueError(f"n_parts={total} is impossible for {len(cats)} objects (1..{sum(cap)})")
    while sum(counts) < total:
        i = int(rng.choice([k for k in range(len(cats)) if counts[k] < cap[k]]))
        counts[i] += 1
    while sum(counts) > total:
        i = int(rng.choice([k for k in range(len(cats)) if counts[k] > 1]))
        counts[i] -= 1
    return counts


def _assign_folds(objects: list[_Object], folds: int, rng: np.random.Generator) -> None:
    """Folds by object, stratified by category: each category is spread over the folds."""
    by_cat: dict[str, list[_Object]] = {}
    for o in objects:
        by_cat.setdefault(o.category.key, []).append(o)
    k = int(rng.integers(folds))
    for key in sorted(by_cat):
        for o in by_cat[key]:
            o.rec.fold = k % folds
            k += 1


def _stem(part_id: str) -> str:
    return part_id.replace("/", "_")


# ---------------------------------------------------------------------------------------------
# Objects, parts and clouds.


def _choose_slots(cat: Category, count: int, rng: np.random.Generator) -> list[tuple[Slot, int]]:
    """``count`` (slot, copy index) pairs; the first slot always, the rest at random."""
    pool = [(s, k) for s in cat.slots for k in range(s.repeat)]
    chosen = [pool[0]]
    rest = pool[1:]
    order = rng.permutation(len(rest))
    chosen.extend(rest[int(j)] for j in order[: count - 1])
    return sorted(chosen, key=lambda sk: (cat.slots.index(sk[0]), sk[1]))


def _make_object(index: int, cat: Category, n_parts: int, config: SyntheticConfig) -> _Object:
    rng = np.random.default_rng([config.seed, 1, index])  # geometry and names
    scan_rng = np.random.default_rng([config.seed, 3, index])  # sensor noise only
    oid = f"obj{index + 1:03d}"
    size = np.array([rng.uniform(*r) for r in cat.size])
    yaw = rng.uniform(np.radians(20), np.radians(70))
    where = np.array([rng.uniform(-0.4, 0.4), rng.uniform(-0.4, 0.4), rng.uniform(*cat.base)])
    pose = Pose(rot_z(yaw), where)
    front = pose.vector(np.array([0.0, -1.0, 0.0]))
    views = scan.camera_directions(front)
    body = trimesh.creation.box(extents=size)
    body.apply_translation([0.0, 0.0, size[2] / 2])
    body.apply_transform(pose.matrix())
    color = np.asarray(cat.colors[int(rng.integers(len(cat.colors)))])
    number = index + 1
    obj = _Object(
        ObjectRec(
            id=oid,
            name=f"{cat.display} {number}",
            category=cat.key,
            fold=0,
            cloud=f"clouds/{oid}.ply",
            meta={
                "yaw_deg": round(float(np.degrees(yaw)), 3),
                "size_m": [round(float(s), 4) for s in size],
            },
        ),
        cat,
    )
    slots = _choose_slots(cat, n_parts, rng)
    for k, (slot, copy) in enumerate(slots, start=1):
        obj.parts.append(_make_part(obj, k, slot, copy, size, pose, views, rng, scan_rng, config))
    body_cloud = scan.capture(
        body,
        config.scene_points,
        color,
        views,
        scan_rng,
        glossy=bool(color.mean() < 0.7 and color.std() < 0.02),
    )
    obj.cloud = _scene(body_cloud, [p.cloud for p in obj.parts], config, scan_rng)
    return obj


def _make_part(
    obj: _Object,
    k: int,
    slot: Slot,
    copy: int,
    size: np.ndarray,
    pose: Pose,
    views: np.ndarray,
    rng: np.random.Generator,
    scan_rng: np.random.Generator,
    config: SyntheticConfig,
) -> _Part:
    mount_kind = "top" if slot.face == "top" else "front"
    shape = build(slot.family, slot.variant, mount_kind, rng)
    if slot.repeat > 1:
        lo, hi = slot.u
        u = lo + (hi - lo) * (copy + 0.5) / slot.repeat + rng.normal(0, 0.005)
    else:
        u = rng.uniform(*slot.u)
    v = rng.uniform(*slot.v)
    rot, origin = face_frame(slot.face, size, u, v)
    mount = Pose(rot, origin).then(pose)
    if shape.family == "dial":  # the pointer shows the current setting: any angle
        spin = rotation_about(np.array([0.0, 0.0, 1.0]), rng.uniform(0, 2 * np.pi))
        shape.mesh.apply_transform(Pose(spin, np.zeros(3)).matrix())
    mesh_world = shape.mesh.copy()
    mesh_world.apply_transform(mount.matrix())
    area = float(shape.mesh.area)
    n_points = int(
        np.clip(
            config.points_per_part * np.sqrt(area / 0.006),
            0.3 * config.points_per_part,
            3 * config.points_per_part,
        )
    )
    cloud = scan.capture(mesh_world, n_points, shape.color, views, scan_rng, glossy=shape.glossy)
    frame = part_frame(cloud.points)
    joint = shape.joint.transformed(mount)
    pid = f"{obj.rec.id}/p{k}"
    articulation = Articulation(
        joint.kind,
        tuple(float(a) for a in joint.axis),  # type: ignore[arg-type]
        tuple(float(a) for a in joint.origin),  # type: ignore[arg-type]
        (float(joint.limits[0]), float(joint.limits[1])),
    )
    names = slot.names
    rec = PartRec(
        id=pid,
        object=obj.rec.id,
        name=names[int(rng.integers(len(names)))],
        label=shape.family,
        cloud=f"clouds/{_stem(pid)}.ply",
        origin=tuple(float(a) for a in frame.origin),  # type: ignore[arg-type]
        q=canonical_quaternion(frame.q),  # type: ignore[arg-type]
        articulation=articulation,
        meta={"family": shape.family, "variant": shape.variant, "face": slot.face},
    )
    return _Part(rec, shape, slot, mount, cloud, frame.origin, frame.q, mesh_world)


def _scene(
    body: Cloud, parts: list[Cloud], config: SyntheticConfig, rng: np.random.Generator
) -> Cloud:
    """Scene cloud of about ``scene_points``: the body's scan plus the part clouds (thinned so
    that they take at most half of the points), so every part's points lie in the scene."""
    total = sum(len(p.points) for p in parts)
    budget = config.scene_points // 2
    chunks_p, chunks_c = [], []
    for p in parts:
        n = len(p.points) if total <= budget else max(1, int(len(p.points) * budget / total))
        idx = np.sort(rng.choice(len(p.points), size=n, replace=False))
        chunks_p.append(p.points[idx])
        chunks_c.append(p.colors[idx])
    used = sum(len(c) for c in chunks_p)
    n_body = min(len(body.points), max(config.scene_points - used, 0))
    idx = np.sort(rng.choice(len(body.points), size=n_body, replace=False))
    points = np.concatenate([body.points[idx], *chunks_p]) if chunks_p else body.points[idx]
    colors = np.concatenate([body.colors[idx], *chunks_c]) if chunks_c else body.colors[idx]
    return Cloud(points.astype(np.float32), colors.astype(np.uint8))


# ---------------------------------------------------------------------------------------------
# Instructions and manuals.


def _task(part: _Part, action_index: int) -> motions.Task:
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


def _make_instructions(
    objects: list[_Object], config: SyntheticConfig, rng: np.random.Generator
) -> list[_Instruction]:
    # Which (part, action) pairs become instructions.
    pairs: list[tuple[int, _Part, int]] = []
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
    by_object: dict[int, list[tuple[_Part, int]]] = {}
    for oi, p, a in pairs:
        by_object.setdefault(oi, []).append((p, a))
    out: list[_Instruction] = []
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
                out.append(_Instruction(rec, p, a, _task(p, a), oi))
    return out


# ---------------------------------------------------------------------------------------------
# Demonstrations.


def _to_part(world: np.ndarray, part: _Part) -> np.ndarray:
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


def _make_demonstrations(
    instructions: list[_Instruction], objects: list[_Object], config: SyntheticConfig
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


def _task_key(ins: _Instruction) -> str:
    """``family/variant/action``: what the instruction asks for (e.g. ``knob/top/cw``)."""
    shape = ins.part.shape
    return f"{shape.family}/{shape.variant}/{shape.actions[ins.action_index].key}"


def _seed_source(
    i: int, instructions: list[_Instruction], folds_of: list[int], rng: np.random.Generator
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
