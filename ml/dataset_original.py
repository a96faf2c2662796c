"""Reader for the original Robobarista dataset layout (the authors' release; DESIGN.md).

The public description of that layout is loose, so this module fixes exactly what it accepts
(docs/dataset-format.md repeats it). Paths are relative to the dataset root ``ROOT``::

    ROOT/folds.json                 {"obj001": 0, ...}  object -> fold (int >= 0); also accepted:
                                    [["obj001", ...], ...] (list index = fold) or
                                    {"0": ["obj001", ...], ...}
    ROOT/objNNN/info.yaml           the object and its parts (see below)
    ROOT/objNNN/manual_KEY.yaml     steps: [[part_id, instruction], ...]  (+ optional title)
    ROOT/objNNN/pointcloud_objNNN_PART[.csv|.txt]   the part's cloud, rows x,y,z,r,g,b
    ROOT/objNNN/pointcloud_objNNN[.csv|.txt]        optional scene cloud, same rows
    ROOT/objNNN/user_input/*.yaml   entries: [{part: PART, uuid: UUID, ...}, ...]
    ROOT/objNNN/user_input/UUID[.txt]   one trajectory per entry (see below)

``info.yaml``: a mapping with optional ``name`` (default: the directory name), optional
``category`` (default: the name, lower-case, digits dropped, spaces -> ``_``) and required
``parts``, which is one of: a list of part ids; a list of mappings with ``id`` and optional
``name``/``label``; a mapping ``part_id -> label`` (string or null) or
``part_id -> {name, label}``. ``label`` is the expert label (``knob``, ``lever``...); null when
absent.

``manual_KEY.yaml``: ``steps`` is a list of ``[part_id, instruction]`` pairs in order; the
optional ``title`` defaults to ``KEY`` with ``_`` as spaces. Every part id must be in info.yaml.

Point cloud files: one point per line, six numbers separated by commas (or white space):
``x, y, z`` in metres (world frame, z up) and ``r, g, b`` in 0..255. One header line that is
not numeric is skipped; blank lines and ``#`` comments are ignored. When the scene cloud file
is missing the scene cloud is the union of the object's part clouds.

``user_input`` entries: ``part`` and ``uuid`` are required. Optional: ``manual`` (the
``KEY`` of manual_KEY.yaml) and ``step`` (1-based) to say which instruction the trajectory
demonstrates -- needed only when the part is named by more than one step; ``worker`` (or
``user``); ``source`` (default ``crowd``); ``status`` (default ``accepted``: the release holds
the submitted trajectories); ``created`` (ISO 8601; default ``1970-01-01T00:00:00Z`` meaning
unknown). Unknown entry keys are kept in the demonstration's ``meta``.

Trajectory files (paper "Trajectory Representation"): one item per line; ``open``,
``close``/``closed``, ``hold``/``holding`` set the gripper state of the waypoints that follow
(anything after the word on that line is ignored); ``[x, y, z, qx, qy, qz, qw]`` is a
waypoint in the PART frame (metres, quaternion x-y-z-w) with the current state. The state
before the first word is ``open``. A state word after the last waypoint adds a waypoint at
the last pose with that state (the gripper acts in place). Blank lines and ``#`` comments are
ignored.

Ids: object ``objNNN`` (the directory name); part ``objNNN/PART``; manual ``objNNN/KEY``;
instruction ``objNNN/KEY/sK`` (K = step); demonstration = the entry's ``uuid``. Cloud keys
(where ``write_dataset`` puts them): ``clouds/objNNN.ply``, ``clouds/objNNN__PART.ply``
(characters outside ``[A-Za-z0-9._-]`` become ``_``).

The part frame is computed from the part cloud with :func:`ml.frames.part_frame` (paper
"Our Solution": -z along gravity, x along the principal axis); the waypoints are taken as given
in that frame. Articulations and meshes are absent (None). Errors are :class:`DatasetError`
naming the relative file and 1-based line (YAML syntax errors included); nothing is returned
until every file has been checked.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass
from datetime import UTC, date, datetime
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ml.dataset import (
    SOURCES,
    STATUSES,
    Cloud,
    Dataset,
    DatasetError,
    DemonstrationRec,
    InstructionRec,
    ObjectRec,
    PartRec,
    Where,
    canonical_quaternion,
    check_references,
    check_timestamp,
    check_trajectory,
    parse_json,
    resolve_inside,
)

UNKNOWN_TIME = "1970-01-01T00:00:00Z"
_STATE_WORDS = {"open": 0, "close": 1, "closed": 1, "hold": 2, "holding": 2}
_CLOUD_SUFFIXES = ("", ".csv", ".txt")
_SAFE = re.compile(r"[^A-Za-z0-9._-]")


# --------------------------------------------------------------------------------------------
# YAML with line numbers.


@dataclass
class _Yaml:
    """A parsed YAML file with the 1-based line of every mapping, sequence and mapping key."""

    rel: str
    data: Any
    lines: dict[int, int]  # id(container) -> line
    key_lines: dict[tuple[int, Any], int]  # (id(mapping), key) -> line of the key
    keep: list[Any]  # holds the containers so that their ids stay valid

    def where(self, obj: Any, default: int = 1) -> Where:
        return Where(self.rel, self.lines.get(id(obj), default))

    def key_where(self, mapping: Any, key: Any) -> Where:
        line = self.key_lines.get((id(mapping), key), self.lines.get(id(mapping), 1))
        return Where(self.rel, line)


def _convert(node: yaml.Node, loader: yaml.SafeLoader, doc: _Yaml) -> Any:
    """Build Python values from the composed node tree, recording where each came from."""
    line = node.start_mark.line + 1
    if isinstance(node, yaml.MappingNode):
        mapping: dict[Any, Any] = {}
        doc.lines[id(mapping)] = line
        doc.keep.append(mapping)
        for key_node, value_node in node.value:
            key = _convert(key_node, loader, doc)
            try:
                mapping[key] = _convert(value_node, loader, doc)
            except TypeError:
                raise DatasetError(
                    doc.rel, key_node.start_mark.line + 1, "a mapping key must be a plain value"
                ) from None
            doc.key_lines[(id(mapping), key)] = key_node.start_mark.line + 1
        return mapping
    if isinstance(node, yaml.SequenceNode):
        seq: list[Any] = []
        doc.lines[id(seq)] = line
        doc.keep.append(seq)
        seq.extend(_convert(item, loader, doc) for item in node.value)
        return seq
    return loader.construct_object(node, deep=True)


def _load_yaml(root: Path, rel: str) -> _Yaml:
    text = _read(root, rel)
    loader = yaml.SafeLoader(text)
    doc = _Yaml(rel, None, {}, {}, [])
    try:
        node = loader.get_single_node()
        doc.data = None if node is None else _convert(node, loader, doc)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark is not None else None
        raise DatasetError(rel, line, f"malformed YAML: {exc.problem or exc.context}") from None
    except yaml.YAMLError as exc:
        raise DatasetError(rel, None, f"malformed YAML: {exc}") from None
    finally:
        loader.dispose()
    return doc


def _read(root: Path, rel: str) -> str:
    path = resolve_inside(root, rel, Where(rel, None), "file")
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        line = path.read_bytes()[: exc.start].count(b"\n") + 1
        raise DatasetError(rel, line, "not valid UTF-8") from None


def _text(value: Any, where: Where, what: str) -> str:
    if isinstance(value, bool) or not isinstance(value, str | int | float) or value == "":
        raise where.error(f"{what} must be a non-empty string, got {value!r}")
    return str(value)


# --------------------------------------------------------------------------------------------
# folds.json, info.yaml, manuals.


def _read_folds(root: Path) -> dict[str, int]:
    rel = "folds.json"
    text = _read(root, rel)
    data = parse_json(text, Where(rel, None))

    def line_of(key: str) -> int:
        pos = text.find(f'"{key}"')
        return text.count("\n", 0, pos) + 1 if pos >= 0 else 1

    folds: dict[str, int] = {}

    def put(obj: Any, fold: Any) -> None:
        where = Where(rel, line_of(str(obj)))
        if not isinstance(obj, str) or not re.fullmatch(r"[A-Za-z0-9._-]+", obj):
            raise where.error(f"object name must be a plain directory name, got {obj!r}")
        if type(fold) is not int or fold < 0:
            raise where.error(f"fold of {obj!r} must be an integer >= 0, got {fold!r}")
        if obj in folds:
            raise where.error(f"object {obj!r} is listed twice")
        folds[obj] = fold

    if isinstance(data, list):
        for k, group in enumerate(data):
            if not isinstance(group, list):
                raise DatasetError(rel, 1, "a list of folds must hold lists of object names")
            for obj in group:
                put(obj, k)
    elif isinstance(data, dict):
        for key, value in data.items():
            if isinstance(value, list):
                if not key.isdigit():
                    raise DatasetError(rel, line_of(key), f"fold key {key!r} must be a number")
                for obj in value:
                    put(obj, int(key))
            else:
                put(key, value)
    else:
        raise DatasetError(rel, 1, "folds.json must be an object or a list")
    if not folds:
        raise DatasetError(rel, 1, "folds.json lists no objects")
    return folds


@dataclass
class _PartInfo:
    key: str
    name: str
    label: str | None
    line: int


def _read_info(root: Path, obj: str) -> tuple[str, str, list[_PartInfo]]:
    doc = _load_yaml(root, f"{obj}/info.yaml")
    info = doc.data
    if not isinstance(info, dict):
        raise DatasetError(doc.rel, 1, "info.yaml must be a mapping with 'parts'")
    top = doc.where(info)
    if "parts" not in info:
        raise top.error("missing key 'parts'")
    name = _text(info.get("name", obj), top, "name")
    default_category = re.sub(r"\s+", "_", re.sub(r"\d+", "", name).strip().lower()) or obj
    category = _text(info.get("category", default_category), top, "category")
    raw = info["parts"]
    parts: list[_PartInfo] = []

    def add(key: Any, spec: Any, where: Where) -> None:
        key = _text(key, where, "part id")
        if isinstance(spec, dict):
            unknown = sorted(set(spec) - {"id", "name", "label"})
            if unknown:
                raise where.error(f"part {key!r}: unknown key(s) {', '.join(map(str, unknown))}")
            pname = _text(spec.get("name", key), where, "part name")
            label = spec.get("label")
        else:
            pname, label = key, spec
        if label is not None:
            label = _text(label, where, "label")
        if any(p.key == key for p in parts):
            raise where.error(f"duplicate part id {key!r}")
        parts.append(_PartInfo(key, pname, label, where.line or 1))

    if isinstance(raw, list):
        for item in raw:
            where = doc.where(item, doc.where(raw).line or 1)
            if isinstance(item, dict):
                if "id" not in item:
                    raise where.error("a part mapping needs an 'id'")
                add(item["id"], item, where)
            else:
                add(item, None, where)
    elif isinstance(raw, dict):
        for key, spec in raw.items():
            add(key, spec, doc.key_where(raw, key))
    else:
        raise top.error("'parts' must be a list or a mapping")
    if not parts:
        raise top.error("object has no parts")
    return name, category, parts


@dataclass
class _Step:
    manual: str  # KEY of manual_KEY.yaml
    title: str
    step: int
    part: str
    text: str
    where: Where


def _read_manual(root: Path, obj: str, path: Path, part_keys: set[str]) -> list[_Step]:
    rel = f"{obj}/{path.name}"
    doc = _load_yaml(root, rel)
    key = path.stem[len("manual_") :]
    if not key:
        raise DatasetError(rel, None, "manual file name needs a key: manual_KEY.yaml")
    data = doc.data
    if not isinstance(data, dict) or "steps" not in data:
        raise DatasetError(rel, 1, "a manual must be a mapping with 'steps'")
    top = doc.where(data)
    unknown = sorted(map(str, set(data) - {"steps", "title"}))
    if unknown:
        raise top.error(f"unknown key(s) {', '.join(unknown)}")
    title = _text(data.get("title", key.replace("_", " ")), top, "title")
    steps = data["steps"]
    if not isinstance(steps, list) or not steps:
        raise top.error("'steps' must be a non-empty list of [part_id, instruction]")
    out = []
    for k, item in enumerate(steps, start=1):
        where = doc.where(item, top.line or 1)
        if not isinstance(item, list) or len(item) != 2:
            raise where.error(f"step {k} must be [part_id, instruction], got {item!r}")
        part = _text(item[0], where, "part id")
        if part not in part_keys:
            raise where.error(f"step {k} names unknown part {part!r} (not in info.yaml)")
        out.append(_Step(key, title, k, part, _text(item[1], where, "instruction"), where))
    return out


# --------------------------------------------------------------------------------------------
# Clouds and trajectories.


def _find(root: Path, obj: str, stem: str) -> str | None:
    for suffix in _CLOUD_SUFFIXES:
        rel = f"{obj}/{stem}{suffix}"
        if (root / rel).exists() or (root / rel).is_symlink():
            return rel
    return None


def read_cloud_csv(root: Path, rel: str) -> Cloud:
    """Rows ``x,y,z,r,g,b`` (see the module docstring) -> :class:`Cloud`; DatasetError."""
    text = _read(root, rel)
    rows: list[list[float]] = []
    numbers: list[int] = []
    first_data = True
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        fields = [f for f in re.split(r"[,\s]+", line) if f]
        try:
            values = [float(f) for f in fields]
        except ValueError:
            if first_data:
                first_data = False
                continue  # a header line such as "x,y,z,r,g,b"
            raise DatasetError(rel, number, f"not a row of numbers: {line[:60]!r}") from None
        first_data = False
        if len(values) != 6:
            raise DatasetError(rel, number, f"expected 6 values x,y,z,r,g,b, got {len(values)}")
        if not all(math.isfinite(v) for v in values):
            raise DatasetError(rel, number, "NaN or infinite value")
        if not all(0.0 <= v <= 255.0 for v in values[3:]):
            raise DatasetError(rel, number, "colour values must lie in 0..255")
        rows.append(values)
        numbers.append(number)
    if not rows:
        raise DatasetError(rel, None, "point cloud has no points")
    arr = np.asarray(rows, dtype=np.float64)
    points = arr[:, :3].astype(np.float32)
    if not np.isfinite(points).all():  # finite in float64 but too large for float32
        bad = int(np.flatnonzero(~np.isfinite(points).all(axis=1))[0])
        raise DatasetError(rel, numbers[bad], "coordinate too large")
    return Cloud(points, np.rint(arr[:, 3:]).astype(np.uint8))


def read_trajectory_text(root: Path, rel: str) -> np.ndarray:
    """A trajectory text file (module docstring) -> ``(m, 8)`` contract array; DatasetError."""
    text = _read(root, rel)
    state = 0
    rows: list[list[float]] = []
    pending: tuple[int, int] | None = None  # a state word not yet followed by a waypoint
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        where = Where(rel, number)
        if line.startswith("["):
            if not line.endswith("]"):
                raise where.error(f"waypoint must be [x, y, z, qx, qy, qz, qw], got {line!r}")
            try:
                values = [float(v) for v in line[1:-1].split(",")]
            except ValueError:
                raise where.error(f"waypoint has a value that is not a number: {line!r}") from None
            if len(values) != 7:
                raise where.error(f"waypoint needs 7 numbers, got {len(values)}")
            if not all(math.isfinite(v) for v in values):
                raise where.error("waypoint has a NaN or infinite value")
            q = canonical_quaternion(values[3:], where)
            rows.append([float(state), *values[:3], *q])
            pending = None
            continue
        word = line.split()[0].lower().rstrip(":,")
        if word not in _STATE_WORDS:
            raise where.error(
                f"expected open, close, hold or a [x, y, z, qx, qy, qz, qw] line; got {line[:40]!r}"
            )
        state = _STATE_WORDS[word]
        pending = (state, number)
    if not rows:
        raise DatasetError(rel, None, "trajectory has no waypoints")
    if pending is not None and pending[0] != rows[-1][0]:
        rows.append([float(pending[0]), *rows[-1][1:]])
    return np.asarray(rows, dtype=np.float64)


def _cloud_key(*names: str) -> str:
    return "clouds/" + "__".join(_SAFE.sub("_", n) for n in names) + ".ply"


# --------------------------------------------------------------------------------------------
# The whole directory.


def read_original(root: str | Path) -> Dataset:
    """Read the original Robobarista layout at ``root`` (module docstring) into a Dataset."""
    from ml.frames import part_frame

    root = Path(root)
    folds = _read_folds(root)
    for entry in sorted(root.iterdir()):
        if entry.is_dir() and (entry / "info.yaml").exists() and entry.name not in folds:
            raise DatasetError("folds.json", None, f"object directory {entry.name!r} has no fold")
    ds = Dataset(
        name=root.name,
        objects=[],
        parts=[],
        instructions=[],
        demonstrations=[],
        clouds={},
        generator="robobarista original layout",
    )
    demo_ids: dict[str, str] = {}
    for obj, fold in folds.items():
        if not (root / obj).is_dir():
            raise DatasetError("folds.json", None, f"object directory {obj!r} not found")
        name, category, infos = _read_info(root, obj)
        part_clouds: list[Cloud] = []
        for info in infos:
            rel = _find(root, obj, f"pointcloud_{obj}_{info.key}")
            if rel is None:
                raise DatasetError(
                    f"{obj}/info.yaml",
                    info.line,
                    f"part {info.key!r}: file {obj}/pointcloud_{obj}_{info.key} not found",
                )
            cloud = read_cloud_csv(root, rel)
            part_clouds.append(cloud)
            frame = part_frame(cloud.points)
            key = _cloud_key(obj, info.key)
            ds.clouds[key] = cloud
            ds.parts.append(
                PartRec(
                    id=f"{obj}/{info.key}",
                    object=obj,
                    name=info.name,
                    label=info.label,
                    cloud=key,
                    origin=tuple(float(v) for v in frame.origin),  # type: ignore[arg-type]
                    q=canonical_quaternion(frame.q),  # type: ignore[arg-type]
                )
            )
        scene_rel = _find(root, obj, f"pointcloud_{obj}")
        if scene_rel is not None:
            scene = read_cloud_csv(root, scene_rel)
        else:
            scene = Cloud(
                np.concatenate([c.points for c in part_clouds]),
                np.concatenate([c.colors for c in part_clouds]),
            )
        ds.clouds[_cloud_key(obj)] = scene
        ds.objects.append(
            ObjectRec(
                obj,
                name,
                category,
                fold,
                _cloud_key(obj),
                meta={"scene_cloud": "file" if scene_rel else "union"},
            )
        )

        steps: list[_Step] = []
        for path in sorted((root / obj).glob("manual_*.y*ml")):
            steps.extend(_read_manual(root, obj, path, {p.key for p in infos}))
        for s in steps:
            ds.instructions.append(
                InstructionRec(
                    id=f"{obj}/{s.manual}/s{s.step}",
                    object=obj,
                    manual=f"{obj}/{s.manual}",
                    manual_title=s.title,
                    step=s.step,
                    text=s.text,
                    part=f"{obj}/{s.part}",
                )
            )
        _read_user_input(root, obj, steps, ds, demo_ids)
    check_references(ds)
    return ds


_ENTRY_KNOWN = {"part", "uuid", "manual", "step", "worker", "user", "source", "status", "created"}


def _read_user_input(
    root: Path, obj: str, steps: list[_Step], ds: Dataset, demo_ids: dict[str, str]
) -> None:
    folder = root / obj / "user_input"
    if not folder.is_dir():
        return
    for path in sorted(folder.glob("*.y*ml")):
        rel = f"{obj}/user_input/{path.name}"
        doc = _load_yaml(root, rel)
        data = doc.data
        if not isinstance(data, dict) or not isinstance(data.get("entries"), list):
            raise DatasetError(rel, 1, "expected a mapping with a list 'entries'")
        for entry in data["entries"]:
            where = doc.where(entry, doc.where(data["entries"]).line or 1)
            if not isinstance(entry, dict):
                raise where.error(f"an entry must be a mapping with part and uuid, got {entry!r}")
            for key in ("part", "uuid"):
                if key not in entry:
                    raise where.error(f"entry lacks {key!r}")
            part = _text(entry["part"], where, "part")
            uuid = _text(entry["uuid"], where, "uuid")
            if not re.fullmatch(r"[A-Za-z0-9._-]+", uuid) or uuid.startswith("."):
                raise where.error(f"uuid {uuid!r} is not a plain file name")
            candidates = [s for s in steps if s.part == part]
            if "manual" in entry:
                candidates = [s for s in candidates if s.manual == str(entry["manual"])]
            if "step" in entry:
                candidates = [s for s in candidates if s.step == entry["step"]]
            if not candidates:
                raise where.error(
                    f"entry {uuid!r}: no manual step acts on part {part!r}"
                    + (" with that manual/step" if {"manual", "step"} & set(entry) else "")
                )
            if len(candidates) > 1:
                raise where.error(
                    f"entry {uuid!r}: part {part!r} is used by "
                    f"{len(candidates)} steps; add 'manual' and 'step'"
                )
            s = candidates[0]
            if uuid in demo_ids:
                raise where.error(f"duplicate uuid {uuid!r} (also in {demo_ids[uuid]})")
            demo_ids[uuid] = rel
            traj_rel = None
            for suffix in ("", ".txt"):
                cand = f"{obj}/user_input/{uuid}{suffix}"
                if (root / cand).exists() or (root / cand).is_symlink():
                    traj_rel = cand
                    break
            if traj_rel is None:
                raise where.error(f"trajectory file {obj}/user_input/{uuid} not found")
            waypoints = read_trajectory_text(root, traj_rel)
            check_trajectory(waypoints, Where(traj_rel, None))
            source = entry.get("source", "crowd")
            status = entry.get("status", "accepted")
            if source not in SOURCES:
                raise where.error(f"source must be one of {', '.join(SOURCES)}; got {source!r}")
            if status not in STATUSES:
                raise where.error(f"status must be one of {', '.join(STATUSES)}; got {status!r}")
            worker = entry.get("worker", entry.get("user"))
            created = _created(entry.get("created", UNKNOWN_TIME), where)
            meta = {str(k): v for k, v in entry.items() if k not in _ENTRY_KNOWN}
            ds.demonstrations.append(
                DemonstrationRec(
                    id=uuid,
                    instruction=f"{obj}/{s.manual}/s{s.step}",
                    source=str(source),
                    worker=None if worker is None else str(worker),
                    status=str(status),
                    created=created,
                    waypoints=waypoints,
                    meta=_plain(meta, where),
                )
            )


def _created(value: Any, where: Where) -> str:
    """ISO 8601 text; YAML turns unquoted times into datetime objects, written back as UTC."""
    if isinstance(value, datetime):
        if value.tzinfo is not None:
            value = value.astimezone(UTC).replace(tzinfo=None)
        return str(value.strftime("%Y-%m-%dT%H:%M:%SZ"))
    if isinstance(value, date):
        return f"{value.isoformat()}T00:00:00Z"
    return check_timestamp(value, where, "created")


def _plain(meta: dict[str, Any], where: Where) -> dict[str, Any]:
    """YAML may give dates and other non-JSON values; keep only what strict JSON can hold."""
    try:
        plain: dict[str, Any] = json.loads(json.dumps(meta, allow_nan=False, default=str))
        return plain
    except ValueError as exc:
        raise where.error(f"entry has a value JSON cannot hold: {exc}") from None
