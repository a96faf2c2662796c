"""Baseline 2, "Object Part Classifier" (paper, "Baselines"; "Is intermediate object part
labeling necessary?").

A multiclass SVM (Crammer-Singer, the formulation of Tsochantaridis et al.; scikit-learn's
``LinearSVC(multi_class="crammer_singer")`` on standardised features) learns the expert part
label (``task_label``: 'handle', 'knob', 'lever', ...) from hand-made point-cloud features
phi(p); a test part is classified, its nearest training part *of the predicted class* in the same
feature space is found, and that part's crowd consensus trajectory tau* is transferred.

The paper's phi(p) is computed on raw clouds (local shape features, histogram of curvatures,
distribution of points). A bundle carries only the occupancy grids ``P``, so phi(p) is derived
from them, per grid (1 cm and 2.5 cm), from the centres of the occupied voxels:

* distribution of points: the share of occupied voxels in each slab along x, y and z (3 x 10)
  and the occupied fraction of the grid;
* extents: per axis the minimum, maximum and standard deviation of the occupied centres;
* curvature proxy: the normalised PCA eigenvalues of the occupied centres (their smallest is
  the "surface variation" PCL uses as curvature) and a histogram (6 bins) of each occupied
  voxel's count of occupied neighbours in its 3 x 3 x 3 block (flat patches, edges and blobs
  give different counts) standing in for the histogram of curvatures.

With a ``P`` that is not occupancy grids, the standardised ``P`` itself is phi(p). The SVM's C
is chosen from {0.01, 0.1, 1, 10} on 10 % of the training tasks held out (classification
accuracy).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.ndimage import convolve
from sklearn.preprocessing import StandardScaler
from sklearn.svm import LinearSVC

from ml.baselines import occupancy
from ml.baselines.library import by_task, consensus_of, demo_distances, demos_of, split_validation

C_GRID = (0.01, 0.1, 1.0, 10.0)
_NEIGHBOUR_BINS = np.array([0, 3, 6, 9, 13, 18, 27])


def _grid_features(occ: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """Features (50,) of one 10 x 10 x 10 occupancy grid (see module docstring)."""
    n = occ.size
    filled = occ > 0.5
    k = int(filled.sum())
    out = [np.array([k / n])]
    total = max(k, 1)
    for axis in range(3):
        other = tuple(a for a in range(3) if a != axis)
        out.append(filled.sum(axis=other) / total)
    pts = centres[filled.ravel()]
    if k >= 1:
        out.append(np.concatenate([pts.min(0), pts.max(0), pts.std(0)]))
    else:
        out.append(np.zeros(9))
    if k >= 3:
        ev = np.sort(np.linalg.eigvalsh(np.cov(pts.T)))[::-1]
        out.append(ev / max(ev.sum(), 1e-12))
    else:
        out.append(np.zeros(3))
    neighbours = convolve(filled.astype(np.int64), np.ones((3, 3, 3), np.int64), mode="constant")
    counts = neighbours[filled] - 1
    hist, _ = np.histogram(counts, bins=_NEIGHBOUR_BINS)
    out.append(hist / total)
    return np.concatenate(out)


def shape_features(P: np.ndarray) -> np.ndarray:
    """phi(p) for every row of ``P``: (n, 100) from occupancy grids, else ``P`` itself."""
    P = np.asarray(P, dtype=np.float64)
    if not occupancy.is_occupancy(P):
        return P
    g = occupancy.grids(P)
    centres = [occupancy.voxel_centres(i) for i in range(g.shape[1])]
    return np.array(
        [
            np.concatenate([_grid_features(row[i], centres[i]) for i in range(len(centres))])
            for row in g
        ]
    )


class PartClassifierModel:
    """Classify the part, then transfer tau* of the nearest training part of that class."""

    name = "part_classifier"
    requires: frozenset[str] = frozenset({"task_label"})

    def __init__(self) -> None:
        self._scaler: StandardScaler | None = None
        self._svm: LinearSVC | None = None
        self._constant: str | None = None
        self._train_x: np.ndarray | None = None
        self._train_label: np.ndarray | None = None
        self._train_demo: np.ndarray | None = None
        self.C = 1.0

    def unsupported(self, bundle: Any) -> str | None:
        labels = np.asarray(bundle.task_label).astype(str)
        if not np.any(labels != ""):
            return "task_label holds no part label"
        return None

    def _features(self, bundle: Any) -> np.ndarray:
        cache = getattr(bundle, "_cache", None)
        if isinstance(cache, dict) and "part_features" in cache:
            return cache["part_features"]
        feats = shape_features(np.asarray(bundle.P))
        if isinstance(cache, dict):
            cache["part_features"] = feats
        return feats

    def fit(self, bundle: Any, train_tasks: np.ndarray, *, seed: int) -> None:
        labels = np.asarray(bundle.task_label).astype(str)
        dist = demo_distances(bundle)
        groups = by_task(demos_of(bundle, train_tasks), np.asarray(bundle.demo_task))
        tasks = np.array([t for t in sorted(groups) if labels[t] != ""], dtype=np.int64)
        if len(tasks) == 0:
            raise ValueError("part_classifier: no training task has both a label and a demo")
        feats = self._features(bundle)
        self._scaler = StandardScaler().fit(feats[tasks])
        x = self._scaler.transform(feats[tasks])
        y = labels[tasks]
        self._train_x, self._train_label = x, y
        self._train_demo = consensus_of(bundle, tasks, dist)
        if len(np.unique(y)) < 2:
            self._constant, self._svm = str(y[0]), None
            return
        self._constant = None
        fit_t, val_t = split_validation(bundle, tasks, seed=seed)
        if len(val_t) and len(np.unique(labels[fit_t])) >= 2:
            xf = self._scaler.transform(feats[fit_t])
            xv = self._scaler.transform(feats[val_t])
            scores = []
            for c in C_GRID:
                svm = LinearSVC(C=c, multi_class="crammer_singer", max_iter=5000)
                svm.fit(xf, labels[fit_t])
                scores.append(float(np.mean(svm.predict(xv) == labels[val_t])))
            self.C = C_GRID[int(np.argmax(scores))]
        self._svm = LinearSVC(C=self.C, multi_class="crammer_singer", max_iter=5000).fit(x, y)

    def classify(self, bundle: Any, tasks: np.ndarray) -> np.ndarray:
        """Predicted part label of each task, (n,) str."""
        if self._scaler is None:
            raise ValueError("part_classifier: predict before fit")
        if self._svm is None:
            return np.full(len(tasks), self._constant, dtype=object).astype(str)
        x = self._scaler.transform(self._features(bundle)[np.asarray(tasks)])
        return self._svm.predict(x).astype(str)

    def predict(self, bundle: Any, test_tasks: np.ndarray) -> np.ndarray:
        test_tasks = np.asarray(test_tasks, dtype=np.int64)
        classes = self.classify(bundle, test_tasks)
        assert self._scaler is not None and self._train_x is not None
        assert self._train_label is not None and self._train_demo is not None
        x = self._scaler.transform(self._features(bundle)[test_tasks])
        out = np.empty(len(test_tasks), dtype=np.int64)
        for i, (row, cls) in enumerate(zip(x, classes, strict=True)):
            same = np.flatnonzero(self._train_label == cls)
            d = np.linalg.norm(self._train_x[same] - row, axis=1)
            out[i] = self._train_demo[same[int(np.argmin(d))]]
        return out
