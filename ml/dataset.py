"""In-memory dataset and the dataset directory format v1 (see docs/dataset-format.md).

A :class:`Dataset` is the one shape that every producer and consumer of Robobarista data shares:
the synthetic generator builds one, ``read_dataset`` loads one from a directory (native v1 or
the original Robobarista layout), ``write_dataset`` writes one deterministically, and the
service maps it to and from SQL rows. Pure files and numpy; no database, no web.

Shapes and units: clouds are ``points (n, 3) float32`` metres in the world frame (z up) and
``colors (n, 3) uint8``; waypoints are the contract array ``(m, 8) float64``
``[g, tx, ty, tz, qx, qy, qz, qw]`` in the part frame (DESIGN.md, paper Sec. "Trajectory
Representation").

Determinism: ``write_dataset`` emits sorted keys, ``repr`` floats, records in list order and
quaternions canonicalised by :func:`canonical_quaternion` (idempotent), so that
``write(read(write(ds)))`` reproduces ``write(ds)`` byte for byte. Readers are all-or-nothing:
every check runs before a :class:`Dataset` is returned, and the first problem raises
:class:`DatasetError` naming the relative file and its 1-based line.
"""

from __future__ import annotations

import json
import math
import os
import shutil
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path, PurePosixPath
from typing import Any

import numpy as np

FORMAT_NAME = "robobarista-dataset"
FORMAT_VERSION = 1
SOURCES = ("crowd", "expert", "seed", "model")
STATUSES = ("pending", "accepted", "rejected", "flagged")
JOINT_TYPES = ("revolute", "prismatic", "fixed")
GRIPPER_NAMES = ("open", "closed", "holding")  # index = contract code g (DESIGN.md)
WAYPOINT_FRAMES = ("part", "world")

HEADER_FILE = "dataset.json"
OBJECTS_FILE = "objects.jsonl"
PARTS_FILE = "parts.jsonl"
INSTRUCTIONS_FILE = "instructions.jsonl"
DEMONSTRATIONS_FILE = "demonstrations.jsonl"
CLOUDS_DIR = "clouds"
MESHES_DIR = "meshes"

_PLY_DTYPE = np.dtype(
    [("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("red", "u1"), ("green", "u1"), ("blue", "u1")]
)
# |q| further than this from 1 is renormalised; closer is kept bit-exact, so canonicalising
# twice changes nothing (a normalised float64 quaternion has |q| - 1 of a few ulp).
_UNIT_TOLERANCE = 1e-12
_ZERO_QUATERNION = 1e-9


class DatasetError(ValueError):
    """A dataset directory that cannot be read: names the file (relative) and 1-based line."""

    def __init__(self, path: str, line: int | None, message: str) -> None:
        self.path = path
        self.line = line
        self.message = message
        where = f"{path}:{line}" if line is not None else path
        super().__init__(f"{where}: {message}")

    def located(self, root: str | os.PathLike[str]) -> str:
        """``ROOT/FILE:LINE: message`` for a command line (the line left out when unknown)."""
        path = Path(self.path)
        shown = path if path.is_absolute() or self.path == str(root) else Path(root) / path
        where = f"{shown}:{self.line}" if self.line is not None else str(shown)
        return f"{where}: {self.message}"


@dataclass
class Cloud:
    """A coloured point cloud: ``points (n, 3) float32`` metres, ``colors (n, 3) uint8``."""

    points: np.ndarray
    colors: np.ndarray


@dataclass
class Articulation:
    """How a part moves: joint type, axis and origin in world coordinates, limits (rad or m)."""

    type: str
    axis: tuple[float, float, float]
    origin: tuple[float, float, float]
    limits: tuple[float, float]


@dataclass
class ObjectRec:
    id: str
    name: str
    category: str
    fold: int
    cloud: str  # relative path of the scene cloud, key into Dataset.clouds
    meta: dict[str, Any] = field(default_factory=dict)


@dataclass
class PartRec:
    id: str
    object: str
    name: str
    label: str | None
    cloud: str  # relative path, key into Dataset.clouds
    origin: tuple[float, float, float]  # part-frame origin, world coordinates (m)
    q: tuple[float, float, float, float]  # part-frame rotation x-y-z-w: p_world = R p_part + o
    articulation: Articulation | None = None
    mesh: str | None = None  # relative path, key into Dataset.meshes
    meta: dict[str, Any] = field(default_factory=dict)


@dataclass
class InstructionRec:
    id: str
    object: str
    manual: str
    manual_title: str
    step: int
    text: str
    part: str


@dataclass
class DemonstrationRec:
    id: str
    instruction: str
    source: str
    worker: str | None
    status: str
    created: str  # ISO 8601 UTC
    waypoints: np.ndarray  # (m, 8) float64, part frame
    meta: dict[str, Any] = field(default_factory=dict)


@dataclass
class Dataset:
    """A whole dataset in memory; ``clouds`` and ``meshes`` are keyed by relative path."""

    name: str
    objects: list[ObjectRec]
    parts: list[PartRec]
    instructions: list[InstructionRec]
    demonstrations: list[DemonstrationRec]
    clouds: dict[str, Cloud]
    meshes: dict[str, bytes] = field(default_factory=dict)
    generator: str = ""


# --------------------------------------------------------------------------------------------
# Small value checks. Each takes (path, line) so that its error names where the value came from.


@dataclass(frozen=True)
class Where:
    path: str
    line: int | None

    def error(self, message: str) -> DatasetError:
        return DatasetError(self.path, self.line, message)


def canonical_quaternion(q: Iterable[float], where: Where | None = None) -> tuple[float, ...]:
    """Return ``q`` (x-y-z-w) as a unit quaternion; idempotent (a unit input is kept bit-exact).

    Raises :class:`DatasetError` (or ``ValueError`` without ``where``) for a zero-length or
    non-finite quaternion.
    """
    w = where or Where("<memory>", None)
    vals = [float(v) for v in q]
    if len(vals) != 4 or not all(math.isfinite(v) for v in vals):
        raise w.error(f"quaternion must be 4 finite numbers, got {vals!r}")
    norm = math.sqrt(sum(v * v for v in vals))
    if norm < _ZERO_QUATERNION:
        raise w.error(f"zero-length quaternion {vals!r}")
    if abs(norm - 1.0) <= _UNIT_TOLERANCE:
        return tuple(vals)
    return tuple(v / norm for v in vals)


def _keys(obj: Any, where: Where, what: str, required: set[str], optional: set[str]) -> None:
    if not isinstance(obj, dict):
        raise where.error(f"{what} must be a JSON object, got {type(obj).__name__}")
    missing = sorted(required - obj.keys())
    if missing:
        raise where.error(f"{what}: missing key(s) {', '.join(missing)}")
    unknown = sorted(obj.keys() - required - optional)
    if unknown:
        raise where.error(f"{what}: unknown key(s) {', '.join(unknown)}")


def _str(value: Any, where: Where, what: str, *, nullable: bool = False) -> Any:
    if value is None and nullable:
        return None
    if not isinstance(value, str) or not value:
        raise where.error(f"{what} must be a non-empty string, got {value!r}")
    return value


def _int(value: Any, where: Where, what: str, *, minimum: int) -> int:
    if type(value) is not int and not isinstance(value, np.integer):
        raise where.error(f"{what} must be an integer, got {value!r}")
    if int(value) < minimum:
        raise where.error(f"{what} must be >= {minimum}, got {value!r}")
    return int(value)


def _number(value: Any, where: Where, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise where.error(f"{what} must be a number, got {value!r}")
    out = float(value)
    if not math.isfinite(out):
        raise where.error(f"{what} must be finite, got {out!r}")
    return out


def _vector(value: Any, n: int, where: Where, what: str) -> tuple[float, ...]:
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, list | tuple) or len(value) != n:
        raise where.error(f"{what} must be a list of {n} numbers, got {value!r}")
    return tuple(_number(v, where, what) for v in value)


def _choice(value: Any, choices: tuple[str, ...], where: Where, what: str) -> str:
    if value not in choices:
        raise where.error(f"{what} must be one of {', '.join(choices)}; got {value!r}")
    return str(value)


def _meta(value: Any, where: Where, what: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise where.error(f"{what} must be a JSON object, got {value!r}")
    try:  # meta must survive our own serialisation: finite numbers, string keys
        json.dumps(value, allow_nan=False, sort_keys=True)
    except (TypeError, ValueError) as exc:
        raise where.error(f"{what} is not serialisable as strict JSON: {exc}") from None
    return value


def check_timestamp(value: Any, where: Where, what: str) -> str:
    """``value`` if it is an ISO 8601 time (``Z`` allowed), else DatasetError."""
    text = str(_str(value, where, what))
    try:
        datetime.fromisoformat(text.replace("Z", "+00:00"))
    except ValueError:
        raise where.error(f"{what} must be an ISO 8601 time, got {text!r}") from None
    return text


def check_relative_path(rel: Any, where: Where, what: str) -> str:
    """Check that ``rel`` is a relative POSIX path with no ``..``; return it unchanged."""
    text = str(_str(rel, where, what))
    if "\\" in text or text.startswith("/") or (len(text) > 1 and text[1] == ":"):
        raise where.error(f"{what} {text!r} must be a relative path using '/'")
    parts = PurePosixPath(text).parts
    if any(p in ("..", ".") for p in parts) or text.endswith("/") or "//" in text:
        raise where.error(f"{what} {text!r} escapes or is not a plain path inside the dataset")
    return text


def resolve_inside(root: Path, rel: str, where: Where, what: str) -> Path:
    """``root / rel`` after checking that it exists and, symlinks resolved, stays inside root."""
    check_relative_path(rel, where, what)
    target = root / rel
    if not target.exists() and not target.is_symlink():
        raise where.error(f"{what} {rel!r}: file not found")
    real_root = root.resolve()
    real = target.resolve()
    if real != real_root and real_root not in real.parents:
        raise where.error(f"{what} {rel!r} resolves outside the dataset directory")
    if not real.is_file():
        raise where.error(f"{what} {rel!r} is not a regular file")
    return target


# --------------------------------------------------------------------------------------------
# PLY clouds (plyfile does the format; we fix the layout and check the values).


def write_ply(cloud: Cloud, path: str | os.PathLike[str]) -> None:
    """Write binary little-endian PLY: ``x y z`` float32 metres, ``red green blue`` uchar."""
    from plyfile import PlyData, PlyElement

    points, colors = _check_cloud(cloud, Where(str(path), None))
    vertex = np.empty(len(points), dtype=_PLY_DTYPE)
    vertex["x"], vertex["y"], vertex["z"] = points[:, 0], points[:, 1], points[:, 2]
    vertex["red"], vertex["green"], vertex["blue"] = colors[:, 0], colors[:, 1], colors[:, 2]
    PlyData([PlyElement.describe(vertex, "vertex")], text=False, byte_order="<").write(str(path))


def read_ply(path: str | os.PathLike[str], *, name: str | None = None) -> Cloud:
    """Read a PLY point cloud (binary or ASCII) with vertex ``x y z`` and optional colours.

    Colours are ``red green blue`` (or ``r g b``) of any integer type clipped to 0..255; a cloud
    without colour gets mid-grey (128). Raises :class:`DatasetError` naming ``name`` (default:
    the path) for an unreadable file, a missing vertex element or coordinate, or NaN/inf.
    """
    from plyfile import PlyData

    where = Where(name or str(path), None)
    try:
        ply = PlyData.read(str(path))
    except Exception as exc:  # plyfile raises several types for a malformed file
        raise where.error(f"not a readable PLY file: {exc}") from None
    if "vertex" not in ply:
        raise where.error("PLY file has no 'vertex' element")
    data = ply["vertex"].data
    names = set(data.dtype.names or ())
    if not {"x", "y", "z"} <= names:
        raise where.error("PLY vertex element lacks x, y or z")
    points = np.stack([data["x"], data["y"], data["z"]], axis=1).astype(np.float32)
    for triple in (("red", "green", "blue"), ("r", "g", "b")):
        if set(triple) <= names:
            raw = np.stack([data[c] for c in triple], axis=1)
            colors = np.clip(raw, 0, 255).astype(np.uint8)
            break
    else:
        colors = np.full((len(points), 3), 128, dtype=np.uint8)
    return Cloud(*_check_cloud(Cloud(points, colors), where))


def _check_cloud(cloud: Cloud, where: Where) -> tuple[np.ndarray, np.ndarray]:
    points = np.asarray(cloud.points)
    colors = np.asarray(cloud.colors)
    if points.ndim != 2 or points.shape[1] != 3:
        raise where.error(f"cloud points must have shape (n, 3), got {points.shape}")
    if colors.shape != points.shape:
        raise where.error(f"cloud colors must have shape {points.shape}, got {colors.shape}")
    points = points.astype(np.float32, copy=False)
    if not np.isfinite(points).all():
        bad = int(np.flatnonzero(~np.isfinite(points).all(axis=1))[0])
        raise where.error(f"point {bad} has a NaN or infinite coordinate")
    if colors.dtype != np.uint8:
        if np.issubdtype(colors.dtype, np.floating) and not np.isfinite(colors).all():
            raise where.error("cloud colors contain NaN or infinity")
        if colors.size and (colors.min() < 0 or colors.max() > 255):
            raise where.error("cloud colors must lie in 0..255")
        colors = colors.astype(np.uint8)
    return points, colors


# --------------------------------------------------------------------------------------------
# Record <-> JSON. `_decode_*` is the single place that checks one record; the writer decodes
# what it encodes, so anything written can be read back.

_OBJECT_KEYS = {"id", "name", "category", "fold", "cloud"}
_PART_KEYS = {"id", "object", "name", "cloud", "frame"}
_PART_OPTIONAL = {"label", "articulation", "mesh", "meta"}
_INSTRUCTION_KEYS = {"id", "object", "manual", "manual_title", "step", "text", "part"}
_DEMO_KEYS = {"id", "instruction", "source", "worker", "status", "created", "waypoints"}
_DEMO_OPTIONAL = {"frame", "meta"}


def _decode_object(d: Any, where: Where) -> ObjectRec:
    _keys(d, where, "object", _OBJECT_KEYS, {"meta"})
    return ObjectRec(
        id=_str(d["id"], where, "id"),
        name=_str(d["name"], where, "name"),
        category=_str(d["category"], where, "category"),
        fold=_int(d["fold"], where, "fold", minimum=0),
        cloud=check_relative_path(d["cloud"], where, "cloud"),
        meta=_meta(d.get("meta", {}), where, "meta"),
    )


def _encode_object(o: ObjectRec) -> dict[str, Any]:
    return {
        "id": o.id,
        "name": o.name,
        "category": o.category,
        "fold": int(o.fold) if isinstance(o.fold, np.integer) else o.fold,
        "cloud": o.cloud,
        "meta": o.meta,
    }


def _decode_articulation(d: Any, where: Where) -> Articulation | None:
    if d is None:
        return None
    _keys(d, where, "articulation", {"type", "axis", "origin", "limits"}, set())
    kind = _choice(d["type"], JOINT_TYPES, where, "articulation.type")
    axis = _vector(d["axis"], 3, where, "articulation.axis")
    if kind != "fixed" and math.sqrt(sum(a * a for a in axis)) < 1e-9:
        raise where.error("articulation.axis must not be zero for a moving joint")
    limits = _vector(d["limits"], 2, where, "articulation.limits")
    if limits[0] > limits[1]:
        raise where.error(f"articulation.limits must be [lo, hi] with lo <= hi, got {limits}")
    origin = _vector(d["origin"], 3, where, "articulation.origin")
    return Articulation(kind, axis, origin, limits)  # type: ignore[arg-type]


def _decode_part(d: Any, where: Where) -> PartRec:
    _keys(d, where, "part", _PART_KEYS, _PART_OPTIONAL)
    frame = d["frame"]
    _keys(frame, where, "frame", {"origin", "q"}, set())
    mesh = d.get("mesh")
    return PartRec(
        id=_str(d["id"], where, "id"),
        object=_str(d["object"], where, "object"),
        name=_str(d["name"], where, "name"),
        label=_str(d.get("label"), where, "label", nullable=True),
        cloud=check_relative_path(d["cloud"], where, "cloud"),
        origin=_vector(frame["origin"], 3, where, "frame.origin"),  # type: ignore[arg-type]
        q=canonical_quaternion(_vector(frame["q"], 4, where, "frame.q"), where),  # type: ignore[arg-type]
        articulation=_decode_articulation(d.get("articulation"), where),
        mesh=None if mesh is None else check_relative_path(mesh, where, "mesh"),
        meta=_meta(d.get("meta", {}), where, "meta"),
    )


def _encode_part(p: PartRec, where: Where) -> dict[str, Any]:
    art = p.articulation
    return {
        "id": p.id,
        "object": p.object,
        "name": p.name,
        "label": p.label,
        "cloud": p.cloud,
        "frame": {"origin": _floats(p.origin), "q": _floats(canonical_quaternion(p.q, where))},
        "articulation": None
        if art is None
        else {
            "type": art.type,
            "axis": _floats(art.axis),
            "origin": _floats(art.origin),
            "limits": _floats(art.limits),
        },
        "mesh": p.mesh,
        "meta": p.meta,
    }


def _decode_instruction(d: Any, where: Where) -> InstructionRec:
    _keys(d, where, "instruction", _INSTRUCTION_KEYS, set())
    return InstructionRec(
        id=_str(d["id"], where, "id"),
        object=_str(d["object"], where, "object"),
        manual=_str(d["manual"], where, "manual"),
        manual_title=_str(d["manual_title"], where, "manual_title"),
        step=_int(d["step"], where, "step", minimum=1),
        text=_str(d["text"], where, "text"),
        part=_str(d["part"], where, "part"),
    )


def _encode_instruction(i: InstructionRec) -> dict[str, Any]:
    return {
        "id": i.id,
        "object": i.object,
        "manual": i.manual,
        "manual_title": i.manual_title,
        "step": int(i.step) if isinstance(i.step, np.integer) else i.step,
        "text": i.text,
        "part": i.part,
    }


def decode_waypoints(items: Any, where: Where) -> np.ndarray:
    """Named waypoints ``[{"gripper", "t", "q"}, ...]`` -> contract array ``(m, 8)`` float64."""
    if not isinstance(items, list) or not items:
        raise where.error("waypoints must be a non-empty list")
    rows = []
    for k, wp in enumerate(items):
        what = f"waypoints[{k}]"
        _keys(wp, where, what, {"gripper", "t", "q"}, set())
        g = _choice(wp["gripper"], GRIPPER_NAMES, where, f"{what}.gripper")
        t = _vector(wp["t"], 3, where, f"{what}.t")
        q = canonical_quaternion(
            _vector(wp["q"], 4, where, f"{what}.q"), Where(where.path, where.line)
        )
        rows.append([float(GRIPPER_NAMES.index(g)), *t, *q])
    return np.asarray(rows, dtype=np.float64)


def encode_waypoints(waypoints: np.ndarray, where: Where) -> list[dict[str, Any]]:
    """Contract array ``(m, 8)`` -> named waypoints (quaternions canonicalised)."""
    arr = np.asarray(waypoints, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 8 or len(arr) == 0:
        raise where.error(f"waypoints must have shape (m>=1, 8), got {arr.shape}")
    out = []
    for k, row in enumerate(arr):
        if row[0] not in (0.0, 1.0, 2.0):
            raise where.error(f"waypoints[{k}] gripper code must be 0, 1 or 2, got {row[0]!r}")
        if not np.isfinite(row).all():
            raise where.error(f"waypoints[{k}] has a NaN or infinite value")
        out.append(
            {
                "gripper": GRIPPER_NAMES[int(row[0])],
                "t": _floats(row[1:4]),
                "q": _floats(canonical_quaternion(row[4:8], where)),
            }
        )
    return out


def _decode_demonstration(
    d: Any, where: Where, frames: dict[str, tuple[np.ndarray, np.ndarray]] | None
) -> tuple[DemonstrationRec, str]:
    _keys(d, where, "demonstration", _DEMO_KEYS, _DEMO_OPTIONAL)
    frame = _choice(d.get("frame", "part"), WAYPOINT_FRAMES, where, "frame")
    waypoints = decode_waypoints(d["waypoints"], where)
    rec = DemonstrationRec(
        id=_str(d["id"], where, "id"),
        instruction=_str(d["instruction"], where, "instruction"),
        source=_choice(d["source"], SOURCES, where, "source"),
        worker=_str(d["worker"], where, "worker", nullable=True),
        status=_choice(d["status"], STATUSES, where, "status"),
        created=check_timestamp(d["created"], where, "created"),
        waypoints=waypoints,
        meta=_meta(d.get("meta", {}), where, "meta"),
    )
    check_trajectory(rec.waypoints, where)
    return rec, frame


def _encode_demonstration(m: DemonstrationRec, where: Where) -> dict[str, Any]:
    return {
        "id": m.id,
        "instruction": m.instruction,
        "source": m.source,
        "worker": m.worker,
        "status": m.status,
        "created": m.created,
        "frame": "part",
        "waypoints": encode_waypoints(m.waypoints, where),
        "meta": m.meta,
    }


def check_trajectory(waypoints: np.ndarray, where: Where) -> None:
    """The shared trajectory contract check (ml.trajectory.validate) with our error location."""
    from ml import trajectory  # local: ml.trajectory may import heavier modules

    try:
        trajectory.validate(waypoints, name="waypoints")
    except ValueError as exc:
        raise where.error(str(exc)) from None


def _floats(values: Iterable[float]) -> list[float]:
    return [float(v) for v in values]


def world_to_part(waypoints: np.ndarray, origin: Iterable[float], q: Iterable[float]) -> np.ndarray:
    """Express world-frame waypoints in the part frame ``(origin, q)`` (``p_w = R p_p + o``)."""
    from ml import trajectory

    converted = trajectory.to_part(
        np.asarray(waypoints, dtype=np.float64),
        np.asarray(list(origin), dtype=np.float64),
        np.asarray(list(q), dtype=np.float64),
    )
    out = np.array(converted, dtype=np.float64)
    for row in out:
        row[4:8] = canonical_quaternion(row[4:8])
    return out


# --------------------------------------------------------------------------------------------
# Cross-record checks, shared by the reader and the writer.


def check_references(ds: Dataset) -> None:
    def unique(ids: Iterable[str], path: str) -> dict[str, int]:
        seen: dict[str, int] = {}
        for line, key in enumerate(ids, start=1):
            if key in seen:
                raise DatasetError(path, line, f"duplicate id {key!r} (first on line {seen[key]})")
            seen[key] = line
        return seen

    objects = unique((o.id for o in ds.objects), OBJECTS_FILE)
    parts = unique((p.id for p in ds.parts), PARTS_FILE)
    instructions = unique((i.id for i in ds.instructions), INSTRUCTIONS_FILE)
    unique((m.id for m in ds.demonstrations), DEMONSTRATIONS_FILE)
    part_object = {p.id: p.object for p in ds.parts}
    for line, o in enumerate(ds.objects, start=1):
        if o.cloud not in ds.clouds:
            raise DatasetError(OBJECTS_FILE, line, f"cloud {o.cloud!r} is not in the dataset")
    for line, p in enumerate(ds.parts, start=1):
        if p.object not in objects:
            raise DatasetError(PARTS_FILE, line, f"part {p.id!r} names unknown object {p.object!r}")
        if p.cloud not in ds.clouds:
            raise DatasetError(PARTS_FILE, line, f"cloud {p.cloud!r} is not in the dataset")
        if p.mesh is not None and p.mesh not in ds.meshes:
            raise DatasetError(PARTS_FILE, line, f"mesh {p.mesh!r} is not in the dataset")
    steps: dict[tuple[str, int], int] = {}
    titles: dict[str, str] = {}
    for line, i in enumerate(ds.instructions, start=1):
        if i.object not in objects:
            raise DatasetError(
                INSTRUCTIONS_FILE, line, f"instruction {i.id!r} names unknown object {i.object!r}"
            )
        if i.part not in parts:
            raise DatasetError(
                INSTRUCTIONS_FILE, line, f"instruction {i.id!r} names unknown part {i.part!r}"
            )
        if part_object[i.part] != i.object:
            raise DatasetError(
                INSTRUCTIONS_FILE,
                line,
                f"part {i.part!r} belongs to object {part_object[i.part]!r}, not {i.object!r}",
            )
        key = (i.manual, i.step)
        if key in steps:
            raise DatasetError(
                INSTRUCTIONS_FILE,
                line,
                f"manual {i.manual!r} has step {i.step} twice (first on line {steps[key]})",
            )
        steps[key] = line
        if titles.setdefault(i.manual, i.manual_title) != i.manual_title:
            raise DatasetError(
                INSTRUCTIONS_FILE, line, f"manual {i.manual!r} has two different titles"
            )
    for line, m in enumerate(ds.demonstrations, start=1):
        if m.instruction not in instructions:
            raise DatasetError(
                DEMONSTRATIONS_FILE,
                line,
                f"demonstration {m.id!r} names unknown instruction {m.instruction!r}",
            )


# --------------------------------------------------------------------------------------------
# Reading.


def _reject_constant(name: str) -> float:
    raise ValueError(f"{name} is not allowed (numbers must be finite)")


def _finite_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise ValueError(f"number {text} is not finite")
    return value


def parse_json(text: str, where: Where) -> Any:
    """Strict JSON: no NaN/Infinity, no overflowing numbers; errors carry the real line."""
    try:
        return json.loads(text, parse_constant=_reject_constant, parse_float=_finite_float)
    except json.JSONDecodeError as exc:
        line = exc.lineno if where.line is None else where.line
        raise DatasetError(
            where.path, line, f"malformed JSON: {exc.msg} (column {exc.colno})"
        ) from None
    except ValueError as exc:
        raise where.error(str(exc)) from None


def _read_text(root: Path, rel: str) -> str:
    path = root / rel
    if not path.exists() and not path.is_symlink():
        raise DatasetError(rel, None, "file not found")
    resolve_inside(root, rel, Where(rel, None), "file")
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        line = path.read_bytes()[: exc.start].count(b"\n") + 1
        raise DatasetError(rel, line, "not valid UTF-8") from None


def _jsonl(root: Path, rel: str) -> Iterator[tuple[Any, Where]]:
    text = _read_text(root, rel)
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    for number, line in enumerate(lines, start=1):
        where = Where(rel, number)
        if not line.strip():
            raise where.error("blank line (one JSON object per line)")
        yield parse_json(line, where), where


def _read_all(rel: str, root: Path, decode: Callable[[Any, Where], Any]) -> list[Any]:
    return [decode(d, where) for d, where in _jsonl(root, rel)]


def read_dataset(dir: str | os.PathLike[str], *, format: str = "auto") -> Dataset:
    """Read a dataset directory: ``"native"`` (format v1), ``"robobarista"`` (the authors'
    original layout, see :mod:`ml.dataset_original`) or ``"auto"`` (original when ``folds.json``
    exists at the top, native otherwise). All-or-nothing: raises :class:`DatasetError`."""
    root = Path(dir)
    if not root.is_dir():
        raise DatasetError(str(dir), None, "dataset directory not found")
    if format == "auto":
        format = "robobarista" if (root / "folds.json").exists() else "native"
    if format == "robobarista":
        from ml.dataset_original import read_original

        return read_original(root)
    if format != "native":
        raise ValueError(f"format must be 'auto', 'native' or 'robobarista', got {format!r}")
    return _read_native(root)


def _read_header(root: Path) -> tuple[str, str]:
    where = Where(HEADER_FILE, None)
    header = parse_json(_read_text(root, HEADER_FILE), where)
    where = Where(HEADER_FILE, 1)
    _keys(header, where, "header", {"format", "version", "units", "up"}, {"name", "generator"})
    if header["format"] != FORMAT_NAME:
        raise where.error(f"format must be {FORMAT_NAME!r}, got {header['format']!r}")
    if header["version"] != FORMAT_VERSION or type(header["version"]) is not int:
        raise where.error(f"unsupported version {header['version']!r} (this reader: 1)")
    if header["units"] != "m":
        raise where.error(f"units must be 'm', got {header['units']!r}")
    if header["up"] != "+z":
        raise where.error(f"up must be '+z', got {header['up']!r}")
    name = header.get("name", "")
    generator = header.get("generator", "")
    if not isinstance(name, str) or not isinstance(generator, str):
        raise where.error("name and generator must be strings")
    return name, generator


def _read_native(root: Path) -> Dataset:
    name, generator = _read_header(root)
    objects = _read_all(OBJECTS_FILE, root, _decode_object)
    parts = _read_all(PARTS_FILE, root, _decode_part)
    instructions = _read_all(INSTRUCTIONS_FILE, root, _decode_instruction)
    demos_with_frames = _read_all(
        DEMONSTRATIONS_FILE, root, lambda d, w: _decode_demonstration(d, w, None)
    )
    clouds: dict[str, Cloud] = {}
    meshes: dict[str, bytes] = {}
    for rel_file, recs in ((OBJECTS_FILE, objects), (PARTS_FILE, parts)):
        for line, rec in enumerate(recs, start=1):
            where = Where(rel_file, line)
            if rec.cloud not in clouds:
                path = resolve_inside(root, rec.cloud, where, "cloud")
                clouds[rec.cloud] = read_ply(path, name=rec.cloud)
            mesh = getattr(rec, "mesh", None)
            if mesh is not None and mesh not in meshes:
                meshes[mesh] = resolve_inside(root, mesh, where, "mesh").read_bytes()
    ds = Dataset(
        name=name,
        objects=objects,
        parts=parts,
        instructions=instructions,
        demonstrations=[rec for rec, _ in demos_with_frames],
        clouds=clouds,
        meshes=meshes,
        generator=generator,
    )
    check_references(ds)
    # World-frame waypoints are converted to the part frame of the instruction's part.
    part_by_id = {p.id: p for p in parts}
    part_of = {i.id: part_by_id[i.part] for i in instructions}
    for line, (rec, frame) in enumerate(demos_with_frames, start=1):
        if frame == "world":
            part = part_of[rec.instruction]
            rec.waypoints = world_to_part(rec.waypoints, part.origin, part.q)
            check_trajectory(rec.waypoints, Where(DEMONSTRATIONS_FILE, line))
    return ds


# --------------------------------------------------------------------------------------------
# Writing.


def _dumps(obj: Any) -> str:
    return json.dumps(
        obj, sort_keys=True, ensure_ascii=False, allow_nan=False, separators=(", ", ": ")
    )


_OWNED = (HEADER_FILE, OBJECTS_FILE, PARTS_FILE, INSTRUCTIONS_FILE, DEMONSTRATIONS_FILE)


def write_dataset(ds: Dataset, dir: str | os.PathLike[str], *, overwrite: bool = False) -> None:
    """Write ``ds`` as a native v1 directory with deterministic bytes.

    The whole dataset is checked first with the reader's own rules (a :class:`DatasetError`
    names the file and line the bad record would have had), so nothing invalid is written.
    ``dir`` must be absent or empty; with ``overwrite=True`` an existing dataset there (its
    JSON files, ``clouds/`` and ``meshes/``) is replaced.
    """
    root = Path(dir)
    header = {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "units": "m",
        "up": "+z",
        "name": ds.name,
        "generator": ds.generator,
    }
    files: dict[str, list[dict[str, Any]]] = {
        OBJECTS_FILE: [],
        PARTS_FILE: [],
        INSTRUCTIONS_FILE: [],
        DEMONSTRATIONS_FILE: [],
    }
    checked = Dataset(ds.name, [], [], [], [], ds.clouds, ds.meshes, ds.generator)
    for line, o in enumerate(ds.objects, start=1):
        d = _encode_object(o)
        checked.objects.append(_decode_object(d, Where(OBJECTS_FILE, line)))
        files[OBJECTS_FILE].append(d)
    for line, p in enumerate(ds.parts, start=1):
        where = Where(PARTS_FILE, line)
        d = _encode_part(p, where)
        checked.parts.append(_decode_part(d, where))
        files[PARTS_FILE].append(d)
    for line, i in enumerate(ds.instructions, start=1):
        d = _encode_instruction(i)
        checked.instructions.append(_decode_instruction(d, Where(INSTRUCTIONS_FILE, line)))
        files[INSTRUCTIONS_FILE].append(d)
    for line, m in enumerate(ds.demonstrations, start=1):
        where = Where(DEMONSTRATIONS_FILE, line)
        d = _encode_demonstration(m, where)
        checked.demonstrations.append(_decode_demonstration(d, where, None)[0])
        files[DEMONSTRATIONS_FILE].append(d)
    check_references(checked)
    clouds = sorted({o.cloud for o in ds.objects} | {p.cloud for p in ds.parts})
    meshes = sorted({p.mesh for p in ds.parts if p.mesh is not None})
    for rel in clouds:
        _check_cloud(ds.clouds[rel], Where(rel, None))

    if root.exists():
        if not root.is_dir():
            raise ValueError(f"{root} exists and is not a directory")
        if any(root.iterdir()):
            if not overwrite:
                raise ValueError(f"{root} is not empty (pass overwrite=True to replace it)")
            for name in _OWNED:
                (root / name).unlink(missing_ok=True)
            for sub in (CLOUDS_DIR, MESHES_DIR):
                shutil.rmtree(root / sub, ignore_errors=True)
    root.mkdir(parents=True, exist_ok=True)
    (root / HEADER_FILE).write_text(_dumps(header) + "\n", encoding="utf-8")
    for rel, rows in files.items():
        with open(root / rel, "w", encoding="utf-8", newline="\n") as fh:
            for row in rows:
                fh.write(_dumps(row) + "\n")
    for rel in clouds:
        target = root / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        write_ply(ds.clouds[rel], target)
    for rel in meshes:
        target = root / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(ds.meshes[rel])
