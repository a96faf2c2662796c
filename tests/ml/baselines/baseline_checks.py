"""Shared checks of the baseline tests: one object fold held out, scored against experts."""

from __future__ import annotations

from typing import Any

import numpy as np

from ml import metrics
from ml.bundle import Bundle


def fit_predict(model: Any, bundle: Bundle, *, test_fold: int = 0, seed: int = 0):
    """Fit on the other folds, predict the test fold; returns (test tasks, predictions)."""
    train = np.flatnonzero(bundle.task_fold != test_fold)
    test = np.flatnonzero(bundle.task_fold == test_fold)
    model.fit(bundle, train, seed=seed)
    pred = np.asarray(model.predict(bundle, test))
    assert pred.shape == (len(test),) and np.issubdtype(pred.dtype, np.integer)
    # the transferred demonstration is a crowd demonstration of a training task
    assert np.isin(bundle.demo_task[pred], train).all()
    assert (bundle.demo_source[pred] == 0).all()
    return test, pred


def mean_dtw(bundle: Bundle, test: np.ndarray, pred: np.ndarray) -> float:
    truth = metrics.ground_truth(bundle)
    return float(metrics.score(pred, truth.demo[test], bundle.dense_list()).mean())


CHANCE_LEVEL = 15.0
"""Mean DTW-MT well below chance on the tiny bundle (chance is about 21 there)."""
