"""What one fit learns from: tasks, the held-out split, the library and T_S / T_D.

Paper, "Label Noise": for each training task i the crowd consensus tau*_i is the demo with the
smallest mean DTW-MT to the task's other demos, and

    T_i,S = {tau : Delta(tau*_i, tau) < t_S}     T_i,D = {tau : Delta(tau*_i, tau) > t_D}

over *all* training demos (so demos of other tasks augment both sets). Without noise handling
(Table 1, "Our Model without Noise Handling") every crowd demo of task i is trusted: T_i,S is the
task's own demos and T_i,D every demo of another task. Delta is DTW-MT on the smoothed
trajectories, computed once per bundle (``Bundle.demo_distances``).

Indices: ``lib`` are bundle demo indices; everything "local" indexes into ``lib`` (demos) or
``fit_tasks`` (tasks).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ml.bundle import CROWD, EXPERT, Bundle
from ml.training.config import TrainConfig


@dataclass
class FitData:
    """Tasks and demos of one fit (bundle indices)."""

    fit_tasks: np.ndarray  # (nf,) tasks trained on
    val_tasks: np.ndarray  # (nv,) held-out tasks (early stopping, threshold choice)
    lib: np.ndarray  # (K,) demos of fit tasks usable for training, allowed sources
    lib_all: np.ndarray  # demos of every training task (fit + val), the prediction library
    lib_task: np.ndarray  # (K,) local fit-task index of each lib demo
    star: np.ndarray  # (nf,) local lib index of each fit task's consensus demo (-1: none)
    val_ref: np.ndarray  # (nv,) bundle demo index of each held-out task's consensus demo
    lib_all_star_dist: np.ndarray  # (len(lib_all),) DTW-MT of each to its own task's tau*
    D_lib: np.ndarray  # (K, K) float32 DTW-MT between lib demos
    D_val: np.ndarray  # (K, nv) float32 held-out score of each lib demo for each held-out task:
    #                    DTW-MT to the task's consensus tau* with noise handling; without it
    #                    (every crowd demo trusted) the mean DTW-MT to all of the task's demos


@dataclass
class Sets:
    """T_S / T_D for one (t_S, t_D) pair, as training items and masks (local indices)."""

    item_task: np.ndarray  # (n_items,) local fit task of each (task, similar demo) item
    item_demo: np.ndarray  # (n_items,) local lib index of the similar demo
    similar: np.ndarray  # (nf, K) bool, T_i,S
    dissimilar: np.ndarray  # (nf, K) bool, T_i,D
    task_delta: np.ndarray  # (nf, nf) float32 Delta between tasks' reference trajectories
    has_demo: np.ndarray  # (nf,) bool, tasks with at least one similar demo
    trusted: np.ndarray  # (K,) bool, lib demos in their own task T_S (all without noise handling)

    def sample_items(self, rng: np.random.Generator, per_task: int) -> np.ndarray:
        """Indices into ``item_*`` for one epoch: up to ``per_task`` random items per task."""
        if per_task <= 0:
            return np.arange(len(self.item_task))
        starts = np.searchsorted(self.item_task, np.arange(len(self.has_demo) + 1))
        out = []
        for a, b in zip(starts[:-1], starts[1:], strict=True):
            if b - a <= per_task:
                out.append(np.arange(a, b))
            elif b > a:
                out.append(a + rng.choice(b - a, size=per_task, replace=False))
        return np.concatenate(out) if out else np.zeros(0, dtype=np.int64)


def source_mask(bundle: Bundle, sources: str) -> np.ndarray:
    """(n_demos,) bool: demos a fit with ``train_sources = sources`` may use."""
    src = bundle.sources()
    if sources == "crowd":
        return src == CROWD
    if sources == "expert":
        return src == EXPERT
    return np.ones(bundle.n_demos, dtype=bool)


def consensus(D: np.ndarray, members: np.ndarray) -> int:
    """Index in ``members`` of the demo with the smallest mean DTW-MT to the others (tau*)."""
    sub = D[np.ix_(members, members)]
    return int(np.argmin(sub.mean(axis=1)))


def split_validation(
    bundle: Bundle, tasks: np.ndarray, cfg: TrainConfig, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Hold out ``val_fraction`` of ``tasks``, whole objects at a time when objects are known."""
    tasks = np.asarray(tasks, dtype=np.int64)
    n_val = int(round(cfg.val_fraction * len(tasks)))
    if n_val < cfg.min_val_tasks or len(tasks) - n_val < 2:
        return tasks, np.zeros(0, dtype=np.int64)
    groups = bundle.task_object[tasks] if bundle.task_object is not None else tasks.astype(str)
    uniq = np.unique(groups)
    rng.shuffle(uniq)
    val: list[int] = []
    for g in uniq:
        if len(val) >= n_val:
            break
        val.extend(tasks[groups == g].tolist())
    val_set = np.array(sorted(val), dtype=np.int64)
    return np.setdiff1d(tasks, val_set), val_set


def prepare(
    bundle: Bundle, train_tasks: np.ndarray, cfg: TrainConfig, rng: np.random.Generator
) -> FitData:
    """Choose the demos and the held-out tasks of a fit; ValueError when nothing is left."""
    allowed = source_mask(bundle, cfg.train_sources)
    train_tasks = np.unique(np.asarray(train_tasks, dtype=np.int64))
    if len(train_tasks) == 0:
        raise ValueError("no training tasks")
    if train_tasks.min() < 0 or train_tasks.max() >= bundle.n_tasks:
        raise ValueError(f"training task indices outside [0, {bundle.n_tasks})")
    with_demo = np.array([bool(np.any(allowed & (bundle.demo_task == t))) for t in train_tasks])
    if not with_demo.any():
        raise ValueError(
            f"the training tasks have no {cfg.train_sources} demonstration to learn from"
        )
    usable = train_tasks[with_demo]
    fit_tasks, val_tasks = split_validation(bundle, usable, cfg, rng)
    lib_all = np.flatnonzero(allowed & np.isin(bundle.demo_task, train_tasks))
    lib = np.flatnonzero(allowed & np.isin(bundle.demo_task, fit_tasks))
    D = bundle.demo_distances()
    task_pos = {int(t): k for k, t in enumerate(fit_tasks)}
    lib_task = np.array([task_pos[int(bundle.demo_task[j])] for j in lib], dtype=np.int64)
    star = np.full(len(fit_tasks), -1, dtype=np.int64)
    for k in range(len(fit_tasks)):
        members = np.flatnonzero(lib_task == k)
        if len(members):
            star[k] = members[consensus(D, lib[members])]
    val_scores = np.zeros((len(lib), len(val_tasks)), dtype=np.float64)
    for k, t in enumerate(val_tasks):
        members = np.flatnonzero(allowed & (bundle.demo_task == t))
        if cfg.noise_handling:
            val_scores[:, k] = D[lib, members[consensus(D, members)]]
        else:
            val_scores[:, k] = D[np.ix_(lib, members)].mean(axis=1)
    star_dist = np.zeros(len(lib_all), dtype=np.float32)
    for t in np.unique(bundle.demo_task[lib_all]):
        rows = np.flatnonzero(bundle.demo_task[lib_all] == t)
        members = lib_all[rows]
        star_dist[rows] = D[members[consensus(D, members)], members]
    val_ref = np.zeros(len(val_tasks), dtype=np.int64)
    for k, t in enumerate(val_tasks):
        members = np.flatnonzero(allowed & (bundle.demo_task == t))
        val_ref[k] = members[consensus(D, members)]
    return FitData(
        fit_tasks=fit_tasks,
        val_tasks=val_tasks,
        lib=lib,
        lib_all=lib_all,
        lib_task=lib_task,
        star=star,
        val_ref=val_ref,
        lib_all_star_dist=star_dist,
        D_lib=np.ascontiguousarray(D[np.ix_(lib, lib)], dtype=np.float32),
        D_val=np.ascontiguousarray(val_scores, dtype=np.float32),
    )


def make_sets(data: FitData, cfg: TrainConfig, t_s: float, t_d: float) -> Sets:
    """T_S / T_D of every fit task (noise handling per ``cfg``)."""
    nf = len(data.fit_tasks)
    own = data.lib_task[None, :] == np.arange(nf)[:, None]  # (nf, K)
    if cfg.noise_handling:
        has = data.star >= 0
        dist = np.where(has[:, None], data.D_lib[np.maximum(data.star, 0)], np.inf)  # (nf, K)
        similar = (dist < t_s) & has[:, None]
        dissimilar = (dist > t_d) & has[:, None]
        ref = np.maximum(data.star, 0)
        task_delta = data.D_lib[np.ix_(ref, ref)]
    else:
        similar = own.copy()
        dissimilar = ~own
        counts = own.sum(axis=1, keepdims=True)
        w = own / np.maximum(counts, 1)  # (nf, K) mean over each task's own demos
        task_delta = w @ data.D_lib.astype(np.float64) @ w.T  # mean Delta between two tasks
    item_task, item_demo = np.nonzero(similar)
    return Sets(
        item_task=item_task.astype(np.int64),
        item_demo=item_demo.astype(np.int64),
        similar=similar,
        dissimilar=dissimilar & ~similar,
        task_delta=np.asarray(task_delta, dtype=np.float32),
        has_demo=np.asarray(similar.any(axis=1)),
        trusted=similar[data.lib_task, np.arange(len(data.lib))],
    )
