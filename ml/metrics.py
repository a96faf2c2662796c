"""Table 1 metrics: DTW-MT per instruction, per manual, accuracy and the accuracy-threshold curve.

Paper, "Results and Discussions": every test pair (p, l) gets one transferred trajectory; its
score is DTW-MT ("Loss Function for Manipulation Trajectory") against the ground truth of that
pair. The first column of Table 1 averages the scores of the instructions of each manual and then
over manuals; the second averages over instructions; "accuracy" is the share of test pairs whose
DTW-MT is below 10, and Fig. 10 varies that threshold (here 0 to 30).

Scoring is done on smooth trajectories (waypoints interpolated at 1 cm / 5 degree steps, paper
"Smooth Trajectory"): the bundle's ``T_dense`` when it carries one, else ``ml.trajectory.smooth``
of its resampled ``T``.

Ground truth (issue 4, item 7): a test task's expert demonstration where it has one (the paper
collected them "for evaluation purposes"), else the crowd consensus tau*_i (paper, "Label Noise":
the crowd demonstration with the smallest mean DTW-MT to the task's other crowd demonstrations).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

ACCURACY_THRESHOLD = 10.0
"""DTW-MT below which a transfer counts as a success (paper, "Results and Discussions")."""

CURVE_THRESHOLDS = np.round(np.arange(0.0, 30.0 + 1e-9, 0.5), 6)
"""Thresholds of the accuracy-versus-threshold curve (paper Fig. 10): 0 to 30 in steps of 0.5."""

CROWD, EXPERT = 0, 1
"""Values of the bundle's optional ``demo_source`` array."""


def _opt(bundle: Any, key: str) -> np.ndarray | None:
    value = getattr(bundle, key, None)
    return None if value is None else np.asarray(value)


def dense_trajectories(bundle: Any) -> list[np.ndarray]:
    """Smooth trajectory of every demonstration, ``(k_i, 8)`` each, in demo order.

    Uses ``T_dense`` split at ``T_dense_offsets`` (``n_demos + 1`` row offsets, first 0) when the
    bundle has them, else interpolates the bundle's ``T (demos, m, 8)`` at 1 cm / 5 degrees.
    """
    dense = _opt(bundle, "T_dense")
    offsets = _opt(bundle, "T_dense_offsets")
    n_demos = len(np.asarray(bundle.T))
    if dense is not None and offsets is not None:
        offsets = offsets.astype(np.int64)
        if len(offsets) == n_demos + 1:
            return [dense[offsets[i] : offsets[i + 1]] for i in range(n_demos)]
        if len(offsets) == n_demos:  # start offsets only
            ends = np.append(offsets[1:], len(dense))
            return [dense[offsets[i] : ends[i]] for i in range(n_demos)]
        raise ValueError(
            f"T_dense_offsets has {len(offsets)} entries; expected {n_demos + 1} (demos + 1)"
        )
    from ml.trajectory import smooth

    return [smooth(np.asarray(t, dtype=np.float64)) for t in np.asarray(bundle.T)]


def consensus(trajs: Sequence[np.ndarray]) -> int:
    """Index in ``trajs`` of tau*: the one with the smallest mean DTW-MT to all of ``trajs``.

    Paper, "Label Noise": tau*_i = argmin_tau (1/n_i) sum_j Delta(tau, tau_ij). Ties go to the
    first. ``trajs`` are the (smooth) crowd demonstrations of one task; at least one.
    """
    if len(trajs) == 0:
        raise ValueError("consensus of an empty set of demonstrations")
    if len(trajs) <= 2:
        return 0  # one or two: every candidate has the same mean distance
    from ml.dtw import pairwise

    dist = np.asarray(pairwise(list(trajs)), dtype=np.float64)
    return int(np.argmin(dist.mean(axis=1)))


@dataclass(frozen=True)
class GroundTruth:
    """Per task the demonstration index that is its ground truth, or -1 (no demonstration).

    ``kind`` per task: ``"expert"``, ``"crowd_consensus"`` or ``"none"``.
    """

    demo: np.ndarray  # (n_tasks,) int64
    kind: np.ndarray  # (n_tasks,) str

    def summary(self) -> dict[str, Any]:
        """What the evaluation JSON says about its ground truth."""
        n_expert = int(np.sum(self.kind == "expert"))
        n_crowd = int(np.sum(self.kind == "crowd_consensus"))
        if n_expert and n_crowd:
            label = "expert where present, else crowd consensus tau*"
        elif n_expert:
            label = "expert"
        else:
            label = "crowd consensus tau*"
        return {
            "kind": label,
            "expert_tasks": n_expert,
            "consensus_tasks": n_crowd,
            "tasks_without_demonstrations": int(np.sum(self.kind == "none")),
        }


def ground_truth(bundle: Any, dense: Sequence[np.ndarray] | None = None) -> GroundTruth:
    """Ground truth demonstration of every task (see the module docstring).

    With several expert demonstrations for one task, their consensus is taken; without
    ``demo_source`` every demonstration counts as crowd.
    """
    demo_task = np.asarray(bundle.demo_task, dtype=np.int64)
    n_tasks = len(np.asarray(bundle.P))
    source = _opt(bundle, "demo_source")
    if source is None:
        source = np.zeros(len(demo_task), dtype=np.int64)
    if dense is None:
        dense = dense_trajectories(bundle)
    demo = np.full(n_tasks, -1, dtype=np.int64)
    kind = np.full(n_tasks, "none", dtype=object)
    order = np.argsort(demo_task, kind="stable")
    bounds = np.searchsorted(demo_task[order], np.arange(n_tasks + 1))
    for task in range(n_tasks):
        members = order[bounds[task] : bounds[task + 1]]
        if len(members) == 0:
            continue
        experts = members[source[members] == EXPERT]
        pool, label = (experts, "expert") if len(experts) else (members, "crowd_consensus")
        if label == "crowd_consensus":
            pool = members[source[members] == CROWD]
            if len(pool) == 0:
                pool = members
        demo[task] = pool[consensus([dense[i] for i in pool])]
        kind[task] = label
    return GroundTruth(demo=demo, kind=kind.astype(str))


def score(
    predicted: Sequence[int] | np.ndarray,
    truth: Sequence[int] | np.ndarray,
    dense: Sequence[np.ndarray],
) -> np.ndarray:
    """DTW-MT between each predicted demonstration and its ground truth, ``(n,)`` float64.

    ``predicted`` and ``truth`` are demonstration indices into ``dense``.
    """
    from ml.dtw import dtw_mt

    if len(predicted) != len(truth):
        raise ValueError(f"{len(predicted)} predictions for {len(truth)} ground truths")
    values = np.array(
        [
            float(dtw_mt(dense[int(p)], dense[int(t)]))
            for p, t in zip(predicted, truth, strict=True)
        ],
        dtype=np.float64,
    )
    if not np.all(np.isfinite(values)):
        raise ValueError("DTW-MT gave a non-finite value; check the trajectories")
    return values


def _check(values: np.ndarray) -> np.ndarray:
    values = np.asarray(values, dtype=np.float64).reshape(-1)
    if len(values) == 0:
        raise ValueError("no DTW-MT values to summarise")
    if not np.all(np.isfinite(values)):
        raise ValueError("DTW-MT values must be finite")
    return values


def per_instruction(values: np.ndarray) -> float:
    """Mean DTW-MT over test pairs (Table 1, "per instruction DTW-MT")."""
    return float(np.mean(_check(values)))


def per_manual(values: np.ndarray, manuals: Sequence[Any]) -> float:
    """Mean over manuals of the mean DTW-MT of each manual's instructions (Table 1, column 1)."""
    values = _check(values)
    ids = np.asarray(manuals)
    if len(ids) != len(values):
        raise ValueError(f"{len(ids)} manual ids for {len(values)} DTW-MT values")
    means = [values[ids == m].mean() for m in np.unique(ids)]
    return float(np.mean(means))


def accuracy(values: np.ndarray, threshold: float = ACCURACY_THRESHOLD) -> float:
    """Share (0..1) of test pairs with DTW-MT strictly below ``threshold``."""
    return float(np.mean(_check(values) < threshold))


def accuracy_curve(
    values: np.ndarray, thresholds: Sequence[float] = tuple(CURVE_THRESHOLDS)
) -> list[list[float]]:
    """``[[threshold, accuracy], ...]`` for each threshold (paper Fig. 10)."""
    values = _check(values)
    return [[float(t), float(np.mean(values < t))] for t in thresholds]


def summarize(values: np.ndarray, manuals: Sequence[Any] | None) -> dict[str, Any]:
    """All Table 1 figures of one fold: accuracy, per-instruction, per-manual (or None), curve."""
    return {
        "accuracy": accuracy(values),
        "dtw_mt_per_instruction": per_instruction(values),
        "dtw_mt_per_manual": None if manuals is None else per_manual(values, manuals),
        "curve": accuracy_curve(values),
        "n": int(len(values)),
    }


def mean_std(per_fold: Sequence[float]) -> dict[str, float]:
    """``{"mean", "std"}`` over folds; std is the population standard deviation (ddof 0)."""
    arr = np.asarray(per_fold, dtype=np.float64)
    return {"mean": float(arr.mean()), "std": float(arr.std())}
