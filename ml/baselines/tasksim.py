"""Baselines 5 and 6, the task-similarity transfers (paper, "Baselines"; Forbes et al. 2014).

The similarity of a test pair (p, l) to a training pair (p', l') is the convex combination

    s = lam * cos(l, l') + (1 - lam) * (1 - d(p, p') / sigma)

of the cosine similarity of the bags of words and the average mutual point-wise distance
``d`` of the two clouds after a fixed number (5) of ICP iterations (``trimesh.registration.icp``,
rigid, no scaling), turned into a similarity with the scale ``sigma``, the median distance
between the held-out and the fitting tasks (any fixed scale only re-parametrises ``lam``).
The points are the centres of the occupied voxels of ``P`` (the bundle has no raw clouds;
:mod:`ml.baselines.occupancy`); with a ``P`` that is not occupancy grids, ``d`` is the Euclidean
distance of the ``P`` rows. ``lam`` is chosen from {0, 0.25, 0.5, 0.75, 1} on 10 % of
the training tasks held out (paper: "10% of the training data as the validation set"),
scored by DTW-MT against the held-out tasks' crowd consensus.

* ``tasksim_random``: a random crowd demonstration of the most similar training task.
* ``tasksim_weights``: the demonstration of that task with the lowest mean DTW-MT to the task's
  other demonstrations (the paper's adaptation of Forbes et al.'s weighting when there is no
  expert seed; the same tau* as noise handling).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from ml.baselines import occupancy
from ml.baselines.library import (
    by_task,
    consensus_of,
    demo_distances,
    demos_of,
    split_validation,
)

LAMBDAS = (0.0, 0.25, 0.5, 0.75, 1.0)
ICP_ITERATIONS = 5
MAX_POINTS = 128


def mutual_distance(a: np.ndarray, b: np.ndarray, *, iterations: int = ICP_ITERATIONS) -> float:
    """Average mutual nearest-point distance (m) of clouds ``a (n,3)``, ``b (k,3)`` after ICP.

    ``a`` is registered onto ``b`` by ``iterations`` rigid ICP steps from the identity (both are
    in their part frames already), then ``(mean_a min_b |a-b| + mean_b min_a |a-b|) / 2``.
    """
    if len(a) >= 3 and len(b) >= 3:
        _, moved, _ = trimesh.registration.icp(
            a, b, max_iterations=iterations, threshold=1e-7, reflection=False, scale=False
        )
    else:
        moved = a
    d_ab, _ = cKDTree(b).query(moved)
    d_ba, _ = cKDTree(moved).query(b)
    return float((d_ab.mean() + d_ba.mean()) / 2.0)


def _shape_distances(bundle: Any, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """Cloud distances (len(rows), len(cols)) between tasks, computed once per distinct part."""
    P = np.asarray(bundle.P)
    cache = getattr(bundle, "_cache", None)
    store: dict[tuple[bytes, bytes], float] = {}
    if isinstance(cache, dict):
        store = cache.setdefault("tasksim_icp", {})
    if not occupancy.is_occupancy(P):
        diff = P[rows][:, None, :] - P[cols][None, :, :]
        return np.sqrt((diff.astype(np.float64) ** 2).sum(-1))
    keys = {int(t): P[t].tobytes() for t in np.concatenate([rows, cols])}
    pts = {k: occupancy.points(P[t], max_points=MAX_POINTS) for t, k in keys.items()}
    out = np.zeros((len(rows), len(cols)))
    for i, r in enumerate(rows):
        for j, c in enumerate(cols):
            key = (keys[int(r)], keys[int(c)])
            if key not in store:
                store[key] = 0.0 if key[0] == key[1] else mutual_distance(pts[key[0]], pts[key[1]])
            out[i, j] = store[key]
    return out


def _cosine(L: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    a = np.asarray(L[rows], dtype=np.float64)
    b = np.asarray(L[cols], dtype=np.float64)
    na = np.linalg.norm(a, axis=1, keepdims=True)
    nb = np.linalg.norm(b, axis=1, keepdims=True)
    return (a @ b.T) / np.maximum(na * nb.T, 1e-12)


class TaskSimilarityModel:
    """Transfer from the most similar training task; ``weights`` picks its consensus demo."""

    requires: frozenset[str] = frozenset()

    def __init__(self, *, weights: bool) -> None:
        self.weights = weights
        self.name = "tasksim_weights" if weights else "tasksim_random"
        self.lam = 0.5
        self.sigma = 0.01
        self._train: np.ndarray | None = None
        self._groups: dict[int, np.ndarray] = {}
        self._choice: dict[int, int] = {}
        self._rng = np.random.default_rng(0)

    def _setup(self, bundle: Any, tasks: np.ndarray, dist: np.ndarray) -> None:
        demo_task = np.asarray(bundle.demo_task, dtype=np.int64)
        self._groups = by_task(demos_of(bundle, tasks), demo_task)
        self._train = np.array(sorted(self._groups), dtype=np.int64)
        self._choice = {
            t: int(g[np.argmin(dist[np.ix_(g, g)].mean(axis=1))]) for t, g in self._groups.items()
        }

    def _pick(self, bundle: Any, queries: np.ndarray, lam: float) -> np.ndarray:
        assert self._train is not None
        shape = _shape_distances(bundle, queries, self._train) / self.sigma
        sim = lam * _cosine(np.asarray(bundle.L), queries, self._train) + (1 - lam) * (1 - shape)
        best = self._train[np.argmax(sim, axis=1)]
        if self.weights:
            return np.array([self._choice[int(t)] for t in best], dtype=np.int64)
        return np.array([self._rng.choice(self._groups[int(t)]) for t in best], dtype=np.int64)

    def fit(self, bundle: Any, train_tasks: np.ndarray, *, seed: int) -> None:
        self._rng = np.random.default_rng(seed)
        dist = demo_distances(bundle)
        fit_tasks, val_tasks = split_validation(bundle, train_tasks, seed=seed)
        if len(val_tasks):
            self._setup(bundle, fit_tasks, dist)
            assert self._train is not None
            med = float(np.median(_shape_distances(bundle, val_tasks, self._train)))
            self.sigma = med if med > 0 else 1.0
            truth = consensus_of(bundle, val_tasks, dist)
            scores = [
                float(np.mean(dist[self._pick(bundle, val_tasks, lam), truth])) for lam in LAMBDAS
            ]
            self.lam = LAMBDAS[int(np.argmin(scores))]
        self._setup(bundle, np.asarray(train_tasks, dtype=np.int64), dist)

    def predict(self, bundle: Any, test_tasks: np.ndarray) -> np.ndarray:
        if self._train is None:
            raise ValueError(f"{self.name}: predict before fit")
        return self._pick(bundle, np.asarray(test_tasks, dtype=np.int64), self.lam)
