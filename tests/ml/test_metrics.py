"""Table 1 metrics against hand-computed cases (ml/metrics.py)."""

from __future__ import annotations

import numpy as np
import pytest

from ml import metrics


def test_accuracy_curve_and_means_on_three_tasks() -> None:
    # three test tasks with known DTW-MT; two manuals: m1 = {task0, task1}, m2 = {task2}
    values = np.array([4.0, 12.0, 10.0])
    manuals = ["m1", "m1", "m2"]
    assert metrics.accuracy(values) == pytest.approx(1 / 3)  # only 4 < 10 (10 is not below 10)
    assert metrics.per_instruction(values) == pytest.approx(26 / 3)
    # per manual: mean(4, 12) = 8 for m1, 10 for m2 -> (8 + 10) / 2 = 9
    assert metrics.per_manual(values, manuals) == pytest.approx(9.0)
    curve = dict((t, a) for t, a in metrics.accuracy_curve(values))
    assert curve[0.0] == 0.0
    assert curve[4.0] == 0.0  # strict: 4 is not below 4
    assert curve[4.5] == pytest.approx(1 / 3)
    assert curve[10.0] == pytest.approx(1 / 3)
    assert curve[10.5] == pytest.approx(2 / 3)
    assert curve[12.5] == 1.0
    assert curve[30.0] == 1.0
    thresholds = [t for t, _ in metrics.accuracy_curve(values)]
    assert thresholds[0] == 0.0 and thresholds[-1] == 30.0 and len(thresholds) == 61


def test_curve_is_monotone() -> None:
    values = np.random.default_rng(0).uniform(0, 40, size=50)
    acc = [a for _, a in metrics.accuracy_curve(values)]
    assert all(b >= a for a, b in zip(acc, acc[1:], strict=False))


def test_summarize_without_manuals_gives_none() -> None:
    s = metrics.summarize(np.array([1.0, 20.0]), None)
    assert s["dtw_mt_per_manual"] is None
    assert s["accuracy"] == 0.5 and s["n"] == 2


def test_mean_std_is_population_std() -> None:
    assert metrics.mean_std([0.5, 0.7]) == pytest.approx({"mean": 0.6, "std": 0.1})


@pytest.mark.parametrize("bad", [np.array([]), np.array([1.0, np.nan]), np.array([np.inf])])
def test_bad_values_raise(bad: np.ndarray) -> None:
    with pytest.raises(ValueError):
        metrics.accuracy(bad)


def test_manual_length_mismatch_raises() -> None:
    with pytest.raises(ValueError, match="manual ids"):
        metrics.per_manual(np.array([1.0, 2.0]), ["a"])


def test_consensus_picks_the_demo_closest_to_the_others() -> None:
    from ml import trajectory as tr

    def line(x: float) -> np.ndarray:
        return tr.smooth(np.array([[0, x, 0, 0.1, 0, 0, 0, 1], [1, x, 0, 0.0, 0, 0, 0, 1]]))

    trajs = [line(0.0), line(0.01), line(0.02), line(0.2)]  # 0.01 is in the middle
    assert metrics.consensus(trajs) == 1
    assert metrics.consensus(trajs[:2]) == 0
    with pytest.raises(ValueError):
        metrics.consensus([])
