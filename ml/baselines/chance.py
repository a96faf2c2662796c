"""Baseline 1, "Random Transfers (chance)": a training trajectory drawn uniformly at random.

Paper, "Baselines": "Trajectories are selected at random from the set of trajectories in the
training set." The draw is seeded by ``fit``'s seed, so a run is reproducible.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ml.baselines.library import demos_of


class ChanceModel:
    """Transfers a uniformly random crowd demonstration of a training task."""

    name = "chance"
    requires: frozenset[str] = frozenset()

    def __init__(self) -> None:
        self._library: np.ndarray | None = None
        self._rng = np.random.default_rng(0)

    def fit(self, bundle: Any, train_tasks: np.ndarray, *, seed: int) -> None:
        self._library = demos_of(bundle, train_tasks)
        self._rng = np.random.default_rng(seed)

    def predict(self, bundle: Any, test_tasks: np.ndarray) -> np.ndarray:
        if self._library is None:
            raise ValueError("chance: predict before fit")
        return self._rng.choice(self._library, size=len(test_tasks)).astype(np.int64)
