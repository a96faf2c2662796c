"""Crowd label-noise handling (paper Section "Label Noise").

For every task i (a part and an instruction) with crowd demonstrations T_i:

* the best candidate tau*_i is the demonstration with the smallest mean DTW-MT to the task's
  demonstrations (``argmin_tau 1/n_i sum_j DTW-MT(tau, tau_ij)``; the paper assumes at least
  half of the crowd tried to do the task right);
* over the whole pool, T_i,S = {tau : DTW-MT(tau*_i, tau) < t_S} (similar: positives, also
  from other tasks, which is the paper's data augmentation) and
  T_i,D = {tau : DTW-MT(tau*_i, tau) > t_D} (dissimilar: negatives).

Edge cases (documented choices where the paper is silent):

* a task with a single demonstration: that demonstration is tau*, trusted as it is (there is
  no one to compare it with); its similar/dissimilar sets are built the same way;
* a task with no demonstration: ``star = -1``, its ``dist`` row is +inf and both sets are
  empty;
* ties in the mean distance: the lowest demonstration index wins.

DTW-MT is applied to the arrays as given: pass smoothed trajectories (``ml.trajectory.smooth``)
to follow the paper. Work and memory: the trajectories are validated and packed once; tau*
needs only the within-task pairs (``ml.dtw.group_means``, parallel over tasks); then the
``(n_tasks, n_demos)`` float32 distances are computed in blocks of ``block`` tasks. Nothing
of size n_demos x n_demos is ever built, so 10,000+ demonstrations are fine.

Default thresholds (see :class:`NoiseConfig`) are on DTW-MT's own scale: one unit is 7.5 mm or
3.75 degrees of error at the part origin, and the paper's experts judged a transfer with
DTW-MT < 10 as likely to succeed (Section "Results and Discussions"); they were checked
against the distance distribution of the synthetic data.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ml.dtw import DEFAULT_PARAMS, DTWParams, Packed, group_means, pack, pairwise


@dataclass(frozen=True)
class NoiseConfig:
    """Thresholds (DTW-MT units) and DTW parameters for :func:`handle_noise`.

    Defaults, chosen on the synthetic data (``ml.synthetic.generate(40, seed=0)``: 478 crowd
    demonstrations of 91 tasks, 159 of them deliberately noisy, smoothed; docs/dtw-mt.md
    "Noise thresholds"):

    * t_s = 5: the careful crowd demonstrations of a task lie at a median 2.7 (95th
      percentile 5.3) from its tau*, so 94 % of them are similar; only 4 % of other tasks'
      demonstrations are (the augmentation the paper wants), and it is half the paper's
      success threshold of 10, a transfer an expert would clearly accept.
    * t_d = 10: the paper's success threshold itself, so "dissimilar" means "would likely fail
      this task". Under 1 % of the careful demonstrations of the task are above it, 40 % of
      the noisy ones and 92 % of other tasks' demonstrations are (other tasks: median 22.7,
      close to the paper's chance level of 28).

    Demonstrations between the two thresholds are in neither set rather than mislabelled.
    block: tasks per pairwise call (memory of one block: block x n_demos float32).
    """

    t_s: float = 5.0
    t_d: float = 10.0
    params: DTWParams = DEFAULT_PARAMS
    block: int = 1024

    def __post_init__(self) -> None:
        if not (math.isfinite(self.t_s) and math.isfinite(self.t_d) and self.t_s > 0):
            raise ValueError(f"NoiseConfig: thresholds must be finite and t_s > 0, got {self}")
        if self.t_d < self.t_s:
            raise ValueError(f"NoiseConfig: t_d ({self.t_d}) must be >= t_s ({self.t_s})")
        if self.block < 1:
            raise ValueError(f"NoiseConfig: block must be >= 1, got {self.block}")


DEFAULT_CONFIG = NoiseConfig()


@dataclass
class NoiseSets:
    """Result of :func:`handle_noise`.

    star: ``(n_tasks,)`` int64, index of tau*_i in the demonstration list, -1 if none.
    dist: ``(n_tasks, n_demos)`` float32, DTW-MT(tau*_i, tau_j); +inf rows for tasks with no
    demonstration. mean: ``(n_demos,)`` float64, each demonstration's mean DTW-MT to its own
    task's demonstrations (0 for a task's only demonstration), useful as a quality score.
    """

    star: np.ndarray
    dist: np.ndarray
    mean: np.ndarray
    config: NoiseConfig

    def similar(self, task: int) -> np.ndarray:
        """Indices of T_task,S: demonstrations with DTW-MT(tau*, tau) < t_S (tau* included)."""
        if self.star[task] < 0:
            return np.empty(0, dtype=np.int64)
        return np.flatnonzero(self.dist[task] < self.config.t_s)

    def dissimilar(self, task: int) -> np.ndarray:
        """Indices of T_task,D: demonstrations with DTW-MT(tau*, tau) > t_D."""
        if self.star[task] < 0:
            return np.empty(0, dtype=np.int64)
        return np.flatnonzero(self.dist[task] > self.config.t_d)


def best_candidate(
    trajs: Sequence[Any], *, params: DTWParams = DEFAULT_PARAMS
) -> tuple[int, np.ndarray]:
    """tau* of one task: (index into ``trajs``, mean DTW-MT of each to all, self included)."""
    mean = group_means(trajs, np.zeros(len(trajs), dtype=np.int64), params=params)
    return int(np.argmin(mean)), mean


def handle_noise(
    trajs: Sequence[Any] | Packed,
    demo_task: Any,
    n_tasks: int,
    config: NoiseConfig = DEFAULT_CONFIG,
) -> NoiseSets:
    """Label-noise handling over a pool of demonstrations.

    trajs: the demonstrations, each ``(m_j, 8)`` (smoothed by the caller), or them already
    packed (``ml.dtw.pack``); demo_task: ``(n_demos,)`` integer task index of each
    demonstration in ``[0, n_tasks)``. ValueError on mismatched lengths, bad task indices or
    malformed trajectories.
    """
    tasks = np.asarray(demo_task)
    if tasks.ndim != 1 or len(tasks) != len(trajs):
        raise ValueError(
            f"handle_noise: demo_task must have shape ({len(trajs)},), got {tasks.shape}"
        )
    if len(trajs) == 0:
        raise ValueError("handle_noise: no demonstrations")
    if n_tasks < 1:
        raise ValueError(f"handle_noise: n_tasks must be >= 1, got {n_tasks}")
    if not np.issubdtype(tasks.dtype, np.integer) and (
        not np.all(np.isfinite(tasks)) or np.any(tasks != np.round(tasks))
    ):
        raise ValueError("handle_noise: demo_task must hold integers")
    tasks = tasks.astype(np.int64)
    if tasks.min() < 0 or tasks.max() >= n_tasks:
        raise ValueError(f"handle_noise: demo_task values must lie in [0, {n_tasks})")

    packed = trajs if isinstance(trajs, Packed) else pack(trajs, params=config.params, name="trajs")
    mean = group_means(packed, tasks, params=config.params)
    # Per task, the demonstration with the smallest mean; ties -> lowest index.
    ranked = np.lexsort((np.arange(len(tasks)), mean, tasks))
    first = np.flatnonzero(np.r_[True, np.diff(tasks[ranked]) != 0])
    star = np.full(n_tasks, -1, dtype=np.int64)
    star[tasks[ranked[first]]] = ranked[first]

    dist = np.full((n_tasks, len(tasks)), np.inf, dtype=np.float32)
    have = np.flatnonzero(star >= 0)
    for start in range(0, len(have), config.block):
        rows = have[start : start + config.block]
        dist[rows] = pairwise(
            packed.take(star[rows]), packed, params=config.params, dtype=np.float32
        )
    return NoiseSets(star=star, dist=dist, mean=mean, config=config)
