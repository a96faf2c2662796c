"""Which demonstrations a baseline may transfer: the crowd demonstrations of training tasks.

The paper collected expert demonstrations "for evaluation purposes" only, so every row except
``ours_experts`` learns from, and transfers, crowd demonstrations. A bundle without
``demo_source`` is all crowd.
"""

from __future__ import annotations

from typing import Any

import numpy as np

CROWD, EXPERT = 0, 1


def demos_of(bundle: Any, tasks: np.ndarray, *, source: int = CROWD) -> np.ndarray:
    """Indices of the demonstrations of ``tasks`` with ``demo_source == source``, ascending.

    Without ``demo_source`` in the bundle every demonstration counts as crowd (and none as
    expert). Raises ValueError when no demonstration is left.
    """
    demo_task = np.asarray(bundle.demo_task, dtype=np.int64)
    keep = np.isin(demo_task, np.asarray(tasks, dtype=np.int64))
    src = getattr(bundle, "demo_source", None)
    if src is not None:
        keep &= np.asarray(src) == source
    elif source != CROWD:
        keep[:] = False
    out = np.flatnonzero(keep)
    if len(out) == 0:
        kind = "crowd" if source == CROWD else "expert"
        raise ValueError(f"the training tasks have no {kind} demonstration to transfer")
    return out


def by_task(demos: np.ndarray, demo_task: np.ndarray) -> dict[int, np.ndarray]:
    """Group demonstration indices by their task: ``{task: demos (ascending)}``."""
    groups: dict[int, list[int]] = {}
    for d in demos:
        groups.setdefault(int(demo_task[d]), []).append(int(d))
    return {t: np.asarray(v, dtype=np.int64) for t, v in groups.items()}


def demo_distances(bundle: Any) -> np.ndarray:
    """DTW-MT between every pair of demonstrations on the scoring trajectories, (n, n).

    Uses the bundle's own cached ``demo_distances()`` when it has smoothed ``T_dense`` (the
    same trajectories the evaluation scores); otherwise computes them once on
    ``ml.metrics.dense_trajectories`` (``T`` smoothed at 1 cm / 5 degrees) and caches them on
    the bundle.
    """
    if getattr(bundle, "T_dense", None) is not None and hasattr(bundle, "demo_distances"):
        return bundle.demo_distances()
    cache = getattr(bundle, "_cache", None)
    if isinstance(cache, dict) and "smoothed_demo_dtw" in cache:
        return cache["smoothed_demo_dtw"]
    from ml import dtw, metrics

    out = np.asarray(dtw.pairwise(metrics.dense_trajectories(bundle)), dtype=np.float32)
    if isinstance(cache, dict):
        cache["smoothed_demo_dtw"] = out
    return out


VALIDATION_FRACTION = 0.1
"""Share of the training tasks a baseline holds out for its hyper-parameters / early stopping."""


def split_validation(
    bundle: Any, train_tasks: np.ndarray, *, seed: int, fraction: float = VALIDATION_FRACTION
) -> tuple[np.ndarray, np.ndarray]:
    """Split training tasks into (fit, validation), validation ~``fraction`` of them.

    Validation tasks are drawn (seeded) among those with at least one crowd demonstration, by
    object when ``task_object`` is present so that a held-out object is wholly held out. With
    fewer than 5 training tasks nothing is held out (validation is empty).
    """
    train_tasks = np.asarray(train_tasks, dtype=np.int64)
    if len(train_tasks) < 5:
        return train_tasks, train_tasks[:0]
    rng = np.random.default_rng(seed)
    crowd = np.unique(np.asarray(bundle.demo_task)[_crowd_mask(bundle)])
    eligible = np.intersect1d(train_tasks, crowd)
    objects = getattr(bundle, "task_object", None)
    n_val = max(1, round(fraction * len(train_tasks)))
    if objects is not None:
        objects = np.asarray(objects)
        names = np.unique(objects[eligible])
        rng.shuffle(names)
        chosen: list[int] = []
        for name in names:
            if len(chosen) >= n_val:
                break
            chosen.extend(int(t) for t in eligible[objects[eligible] == name])
        val = np.array(sorted(chosen), dtype=np.int64)
    else:
        val = np.sort(rng.choice(eligible, size=min(n_val, len(eligible)), replace=False))
    fit = np.setdiff1d(train_tasks, val)
    if len(fit) == 0:
        return train_tasks, train_tasks[:0]
    return fit, val


def _crowd_mask(bundle: Any) -> np.ndarray:
    src = getattr(bundle, "demo_source", None)
    n = len(np.asarray(bundle.demo_task))
    return np.ones(n, dtype=bool) if src is None else np.asarray(src) == CROWD


def consensus_of(bundle: Any, tasks: np.ndarray, dist: np.ndarray) -> np.ndarray:
    """tau* per task: its crowd demonstration with the least mean DTW-MT to the others.

    Paper, "Label Noise". ``dist`` is :func:`demo_distances`; every task needs a crowd demo.
    """
    groups = by_task(demos_of(bundle, tasks), np.asarray(bundle.demo_task, dtype=np.int64))
    out = []
    for t in np.asarray(tasks):
        g = groups.get(int(t))
        if g is None:
            raise ValueError(f"task {int(t)} has no crowd demonstration")
        out.append(g[np.argmin(dist[np.ix_(g, g)].mean(axis=1))])
    return np.asarray(out, dtype=np.int64)
