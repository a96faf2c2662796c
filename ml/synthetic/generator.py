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

import numpy as np
import trimesh

from ml.dataset import Articulation, Cloud, Dataset, ObjectRec, PartRec, canonical_quaternion
from ml.frames import part_frame
from ml.synthetic import scan
from ml.synthetic.built import BuiltObject, BuiltPart
from ml.synthetic.config import SyntheticConfig
from ml.synthetic.demonstrations import make_demonstrations
from ml.synthetic.geometry import Pose, rot_z, rotation_about
from ml.synthetic.instructions import make_instructions
from ml.synthetic.objects import BY_KEY, CATEGORIES, COVERAGE_FIRST, Category, Slot, face_frame
from ml.synthetic.shapes import build

GENERATOR_VERSION = "1"
_Y_UP = np.array([[1.0, 0, 0, 0], [0, 0, 1.0, 0], [0, -1.0, 0, 0], [0, 0, 0, 1.0]])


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
    return generate(116, seed=seed, **defaults)  # type: ignore[arg-type]


def generate_from(config: SyntheticConfig) -> Dataset:
    """:func:`generate` with a ready :class:`SyntheticConfig`."""
    plan = np.random.default_rng([config.seed, 0])
    categories = _plan_categories(config.n_objects, plan)
    counts = _plan_part_counts(categories, config.n_parts, plan)
    objects = [_make_object(i, BY_KEY[key], counts[i], config) for i, key in enumerate(categories)]
    _assign_folds(objects, config.folds, plan)
    instructions = make_instructions(objects, config, plan)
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
                glb = mesh.export(file_type="glb")
                assert isinstance(glb, bytes)
                ds.meshes[p.rec.mesh] = glb
    ds.demonstrations = make_demonstrations(instructions, objects, config)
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


def _assign_folds(objects: list[BuiltObject], folds: int, rng: np.random.Generator) -> None:
    """Folds by object, stratified by category: each category is spread over the folds."""
    by_cat: dict[str, list[BuiltObject]] = {}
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


def _make_object(index: int, cat: Category, n_parts: int, config: SyntheticConfig) -> BuiltObject:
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
    obj = BuiltObject(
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
    obj: BuiltObject,
    k: int,
    slot: Slot,
    copy: int,
    size: np.ndarray,
    pose: Pose,
    views: np.ndarray,
    rng: np.random.Generator,
    scan_rng: np.random.Generator,
    config: SyntheticConfig,
) -> BuiltPart:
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
    return BuiltPart(rec, shape, slot, mount, cloud, frame.origin, frame.q, mesh_world)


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
