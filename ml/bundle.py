"""The feature bundle: the arrays that training and evaluation consume (docs/feature-bundle.md).

A *task* is one (part point cloud, instruction) pair, i.e. one instruction of the dataset; a
*demo* is one demonstrated trajectory for a task. A bundle is one ``.npz`` file that holds

    P (n_tasks, Np) float32         point-cloud features (any Np; ours: 2,000 occupancy cells)
    L (n_tasks, Nl) float32         language features (any Nl; ours: bag of words)
    T (n_demos, m, 8) float64       demos resampled to m waypoints, contract layout, part frame
    demo_task (n_demos,) int64      task index of each demo
    task_fold (n_tasks,) int64      cross-validation fold of each task (by object)

and optionally ``task_manual``, ``task_object``, ``task_label`` (str, "" = unknown),
``demo_source`` (int64, 0 crowd, 1 expert), ``T_dense`` (sum of k_j, 8) + ``T_dense_offsets``
(n_demos + 1,) (the 1 cm / 5 degree smoothed demos, for scoring), ``vocabulary`` (Nl,) str,
``task_ids``, ``task_text`` (n_tasks,) str and ``demo_ids`` (n_demos,) str.

Loading never unpickles (``np.load(allow_pickle=False)``) and validates everything, so a bad
bundle fails with a ValueError that names the array before any training starts.
"""

from __future__ import annotations

import hashlib
import io
import os
import tempfile
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from ml.dataset import Dataset

BUNDLE_FORMAT = "robobarista-features"
BUNDLE_VERSION = 1
CROWD, EXPERT = 0, 1
REQUIRED = ("P", "L", "T", "demo_task", "task_fold")
OPTIONAL = (
    "task_manual",
    "task_object",
    "task_label",
    "demo_source",
    "T_dense",
    "T_dense_offsets",
    "vocabulary",
    "task_ids",
    "task_text",
    "demo_ids",
)


@dataclass
class Bundle:
    """Feature bundle arrays (see module docstring); validated on construction."""

    P: np.ndarray
    L: np.ndarray
    T: np.ndarray
    demo_task: np.ndarray
    task_fold: np.ndarray
    task_manual: np.ndarray | None = None
    task_object: np.ndarray | None = None
    task_label: np.ndarray | None = None
    demo_source: np.ndarray | None = None
    T_dense: np.ndarray | None = None
    T_dense_offsets: np.ndarray | None = None
    vocabulary: np.ndarray | None = None
    task_ids: np.ndarray | None = None
    task_text: np.ndarray | None = None
    demo_ids: np.ndarray | None = None
    _cache: dict[str, Any] = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        self.P = _float(self.P, "P", 2, np.float32)
        self.L = _float(self.L, "L", 2, np.float32)
        self.T = _float(self.T, "T", 3, np.float64)
        self.demo_task = _int(self.demo_task, "demo_task")
        self.task_fold = _int(self.task_fold, "task_fold")
        n_tasks, n_demos = self.P.shape[0], self.T.shape[0]
        if n_tasks == 0:
            raise ValueError("bundle has no tasks (P has 0 rows)")
        if self.L.shape[0] != n_tasks:
            raise ValueError(f"L has {self.L.shape[0]} rows but P has {n_tasks} (one per task)")
        if self.P.shape[1] == 0:
            raise ValueError("P has no columns (Np = 0)")
        if self.L.shape[1] == 0:
            raise ValueError("L has no columns: empty vocabulary")
        if self.T.shape[2] != 8 or self.T.shape[1] < 1:
            raise ValueError(f"T must be (n_demos, m, 8) with m >= 1, got {self.T.shape}")
        _check_trajectories(self.T, "T")
        _length(self.demo_task, n_demos, "demo_task", "demos (rows of T)")
        _length(self.task_fold, n_tasks, "task_fold", "tasks (rows of P)")
        if n_demos and (self.demo_task.min() < 0 or self.demo_task.max() >= n_tasks):
            raise ValueError(f"demo_task has task indices outside [0, {n_tasks})")
        if self.task_fold.min() < 0:
            raise ValueError("task_fold has negative folds")
        for name in ("task_manual", "task_object", "task_label", "task_ids", "task_text"):
            arr = getattr(self, name)
            if arr is not None:
                setattr(self, name, _length(_str(arr, name), n_tasks, name, "tasks"))
        if self.demo_ids is not None:
            self.demo_ids = _length(_str(self.demo_ids, "demo_ids"), n_demos, "demo_ids", "demos")
        if self.vocabulary is not None:
            self.vocabulary = _length(
                _str(self.vocabulary, "vocabulary"), self.L.shape[1], "vocabulary", "columns of L"
            )
        if self.demo_source is not None:
            self.demo_source = _length(
                _int(self.demo_source, "demo_source"), n_demos, "demo_source", "demos"
            )
            if not np.isin(self.demo_source, (CROWD, EXPERT)).all():
                raise ValueError("demo_source must be 0 (crowd) or 1 (expert)")
        self._check_dense()

    def _check_dense(self) -> None:
        if (self.T_dense is None) != (self.T_dense_offsets is None):
            raise ValueError("T_dense and T_dense_offsets come together or not at all")
        if self.T_dense is None:
            return
        self.T_dense = _float(self.T_dense, "T_dense", 2, np.float64)
        if self.T_dense.shape[1] != 8:
            raise ValueError(f"T_dense must be (k, 8), got {self.T_dense.shape}")
        _check_trajectories(self.T_dense[None], "T_dense")
        off = _length(
            _int(self.T_dense_offsets, "T_dense_offsets"),
            self.n_demos + 1,
            "T_dense_offsets",
            "demos + 1",
        )
        if off[0] != 0 or off[-1] != len(self.T_dense) or np.any(np.diff(off) < 1):
            raise ValueError(
                "T_dense_offsets must start at 0, end at len(T_dense) and grow by >= 1"
            )
        self.T_dense_offsets = off

    # ---- sizes and views -------------------------------------------------------------------
    @property
    def n_tasks(self) -> int:
        return int(self.P.shape[0])

    @property
    def n_demos(self) -> int:
        return int(self.T.shape[0])

    def has(self, key: str) -> bool:
        """Whether an optional array is present (and, for demo_source, holds experts)."""
        if key == "experts":
            return self.demo_source is not None and bool((self.demo_source == EXPERT).any())
        return getattr(self, key, None) is not None

    def sources(self) -> np.ndarray:
        """demo_source, or all crowd (0) when the bundle has none: (n_demos,) int64."""
        if self.demo_source is None:
            return np.zeros(self.n_demos, dtype=np.int64)
        return self.demo_source

    def dense(self, j: int) -> np.ndarray:
        """Demo ``j`` for scoring: its smoothed trajectory when present, else ``T[j]``."""
        if self.T_dense is None or self.T_dense_offsets is None:
            return self.T[j]
        return self.T_dense[self.T_dense_offsets[j] : self.T_dense_offsets[j + 1]]

    def dense_list(self) -> list[np.ndarray]:
        return [self.dense(j) for j in range(self.n_demos)]

    def demo_distances(self) -> np.ndarray:
        """DTW-MT between every pair of demos on the scoring trajectories, (n, n) float32.

        Computed once per bundle with ``ml.dtw.pairwise`` and cached on the object, so the
        folds and variants of an evaluation share it.
        """
        if "demo_dtw" not in self._cache:
            from ml import dtw

            trajs = self.dense_list()
            self._cache["demo_dtw"] = dtw.pairwise(trajs, dtype=np.float32)
        return self._cache["demo_dtw"]

    def select_demos(self, keep: np.ndarray) -> Bundle:
        """A bundle with the same tasks and only the demos where ``keep`` (n_demos,) is True."""
        keep = np.asarray(keep, dtype=bool)
        if keep.shape != (self.n_demos,):
            raise ValueError(f"keep must have shape ({self.n_demos},)")
        idx = np.flatnonzero(keep)
        kw: dict[str, Any] = {
            k: v for k, v in self.arrays().items() if k not in ("T_dense", "T_dense_offsets")
        }
        for name in ("T", "demo_task", "demo_source", "demo_ids"):
            if name in kw:
                kw[name] = kw[name][idx]
        if self.T_dense is not None:
            rows = [self.dense(int(j)) for j in idx]
            kw["T_dense"] = np.concatenate(rows) if rows else None
            kw["T_dense_offsets"] = (
                np.concatenate([[0], np.cumsum([len(r) for r in rows])]) if rows else None
            )
        out = Bundle(**kw)
        if "demo_dtw" in self._cache:
            out._cache["demo_dtw"] = self._cache["demo_dtw"][np.ix_(idx, idx)]
        return out

    def arrays(self) -> dict[str, np.ndarray]:
        out: dict[str, np.ndarray] = {}
        for f in fields(self):
            if f.name.startswith("_"):
                continue
            value = getattr(self, f.name)
            if value is not None:
                out[f.name] = value
        return out


def _float(arr: Any, name: str, ndim: int, dtype: type) -> np.ndarray:
    try:
        out: np.ndarray = np.asarray(arr, dtype=dtype)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: not a numeric array ({exc})") from None
    if out.ndim != ndim:
        raise ValueError(f"{name} must have {ndim} dimensions, got shape {out.shape}")
    if not np.all(np.isfinite(out)):
        bad = np.argwhere(~np.isfinite(out))[0].tolist()
        raise ValueError(f"{name} has NaN or infinite values (first at index {bad})")
    return out


def _int(arr: Any, name: str) -> np.ndarray:
    a = np.asarray(arr)
    if a.ndim != 1:
        raise ValueError(f"{name} must be 1-D, got shape {a.shape}")
    integral = np.issubdtype(a.dtype, np.integer)
    if (
        a.size
        and not integral
        and (not np.issubdtype(a.dtype, np.floating) or not np.all(a == np.round(a)))
    ):
        raise ValueError(f"{name} must hold integers, got dtype {a.dtype}")
    return a.astype(np.int64)


def _str(arr: Any, name: str) -> np.ndarray:
    a = np.asarray(arr)
    if a.ndim != 1:
        raise ValueError(f"{name} must be 1-D, got shape {a.shape}")
    if a.size and a.dtype.kind not in "US":
        raise ValueError(f"{name} must hold strings, got dtype {a.dtype}")
    return a.astype(str)


def _length(a: np.ndarray, n: int, name: str, what: str) -> np.ndarray:
    if len(a) != n:
        raise ValueError(f"{name} has length {len(a)} but the bundle has {n} {what}")
    return a


def _check_trajectories(T: np.ndarray, name: str) -> None:
    g = T[..., 0]
    if not np.isin(g, (0, 1, 2)).all():
        raise ValueError(f"{name}: gripper column must be 0, 1 or 2")
    norms = np.linalg.norm(T[..., 4:8], axis=-1)
    if T.size and np.any(norms < 1e-9):
        raise ValueError(f"{name}: zero-length quaternion")


def bundle_hash(bundle: Bundle) -> str:
    """SHA-256 over every array (name, dtype, shape, bytes) in name order: the data's identity."""
    h = hashlib.sha256()
    for name, arr in sorted(bundle.arrays().items()):
        a = np.ascontiguousarray(arr)
        h.update(f"{name}|{a.dtype.str}|{a.shape}|".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def save_bundle(bundle: Bundle, path: str | os.PathLike[str]) -> None:
    """Write ``bundle`` as an uncompressed ``.npz`` (no object arrays), atomically."""
    path = Path(path)
    buf = io.BytesIO()
    arrays = bundle.arrays()
    arrays["format"] = np.array(BUNDLE_FORMAT)
    arrays["version"] = np.array(BUNDLE_VERSION)
    np.savez(buf, **arrays)  # type: ignore[arg-type]
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(buf.getvalue())
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def load_bundle(path: str | os.PathLike[str]) -> Bundle:
    """Read and validate a bundle; ValueError (naming the file) on anything wrong."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except FileNotFoundError:
        raise ValueError(f"{path}: no such bundle file") from None
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path}: not a readable .npz bundle ({exc})") from None
    missing = [k for k in REQUIRED if k not in arrays]
    if missing:
        raise ValueError(f"{path}: bundle lacks required array(s) {', '.join(missing)}")
    if "version" in arrays and int(arrays["version"]) > BUNDLE_VERSION:
        raise ValueError(f"{path}: bundle version {int(arrays['version'])} is newer than supported")
    unknown = set(arrays) - set(REQUIRED) - set(OPTIONAL) - {"format", "version"}
    if unknown:
        raise ValueError(f"{path}: unknown array(s) {', '.join(sorted(unknown))}")
    kwargs = {k: v for k, v in arrays.items() if k in REQUIRED or k in OPTIONAL}
    try:
        return Bundle(**kwargs)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None


def bundle_from_dataset(
    ds: Dataset,
    *,
    vocabulary: Any = None,
    sources: tuple[str, ...] = ("crowd", "expert"),
    exclude_status: tuple[str, ...] = ("rejected",),
    dense: bool = True,
) -> Bundle:
    """Dataset -> Bundle: one task per instruction, one demo per kept demonstration.

    ``vocabulary`` (an ``ml.features.Vocabulary``) defaults to one fitted on all instructions of
    ``ds``; training masks the words that its training tasks never use (ml/model.py), which is
    the same as fitting on the training instructions. Demonstrations whose source is not in
    ``sources`` or whose status is in ``exclude_status`` are left out.
    """
    from ml import features
    from ml import trajectory as tr

    parts = {p.id: p for p in ds.parts}
    objects = {o.id: o for o in ds.objects}
    if not ds.instructions:
        raise ValueError(f"dataset {ds.name!r} has no instructions")
    vocab = vocabulary or features.Vocabulary.fit([i.text for i in ds.instructions])
    P = np.zeros((len(ds.instructions), features.N_P), dtype=np.float32)
    occ_cache: dict[str, np.ndarray] = {}
    for k, ins in enumerate(ds.instructions):
        part = parts.get(ins.part)
        if part is None:
            raise ValueError(f"instruction {ins.id!r} refers to unknown part {ins.part!r}")
        if part.id not in occ_cache:
            cloud = ds.clouds.get(part.cloud)
            if cloud is None:
                raise ValueError(f"part {part.id!r}: cloud {part.cloud!r} is missing")
            occ_cache[part.id] = features.part_occupancy(cloud.points, part.origin, part.q)
        P[k] = occ_cache[part.id]
    L = vocab.transform([i.text for i in ds.instructions])
    task_index = {ins.id: k for k, ins in enumerate(ds.instructions)}
    kept = [
        d
        for d in ds.demonstrations
        if d.source in sources and d.status not in exclude_status and d.instruction in task_index
    ]
    T = np.zeros((len(kept), features.M_WAYPOINTS, 8), dtype=np.float64)
    dense_rows: list[np.ndarray] = []
    for j, d in enumerate(kept):
        smooth = tr.smooth(tr.validate(d.waypoints, name=f"demonstration {d.id}"))
        T[j] = tr.resample(smooth, features.M_WAYPOINTS)
        dense_rows.append(smooth)
    offsets = np.zeros(len(kept) + 1, dtype=np.int64)
    offsets[1:] = np.cumsum([len(r) for r in dense_rows])
    return Bundle(
        P=P,
        L=L,
        T=T,
        demo_task=np.array([task_index[d.instruction] for d in kept], dtype=np.int64),
        task_fold=np.array([objects[i.object].fold for i in ds.instructions], dtype=np.int64),
        task_manual=np.array([i.manual for i in ds.instructions], dtype=str),
        task_object=np.array([i.object for i in ds.instructions], dtype=str),
        task_label=np.array([parts[i.part].label or "" for i in ds.instructions], dtype=str),
        demo_source=np.array([1 if d.source == "expert" else 0 for d in kept], dtype=np.int64),
        T_dense=np.concatenate(dense_rows) if dense and kept else None,
        T_dense_offsets=offsets if dense and kept else None,
        vocabulary=np.array(vocab.words, dtype=str),
        task_ids=np.array([i.id for i in ds.instructions], dtype=str),
        task_text=np.array([i.text for i in ds.instructions], dtype=str),
        demo_ids=np.array([d.id for d in kept], dtype=str),
    )
