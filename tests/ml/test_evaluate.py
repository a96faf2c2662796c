"""Cross-validation by object fold (ml/evaluate.py): splits, scoring, skips, bad input."""

from __future__ import annotations

import numpy as np
import pytest

from ml import evaluate, metrics
from ml import trajectory as tr
from ml.bundle import Bundle
from ml.dtw import dtw_mt


def _traj(dx: float, turn: float = 0.0) -> np.ndarray:
    h = np.sin(turn / 2)
    q = [h, 0.0, 0.0, np.cos(turn / 2)]
    return np.array(
        [
            [0, dx, 0.0, 0.10, *q],
            [1, dx, 0.0, 0.01, *q],
            [1, dx + 0.03, 0.0, 0.01, *q],
            [0, dx + 0.03, 0.0, 0.08, *q],
        ]
    )


def make_bundle(
    *, n_tasks: int = 6, folds: int = 3, experts: bool = True, empty_tasks: tuple[int, ...] = ()
) -> Bundle:
    """Task t: object t // 2, fold (t // 2) % folds, two crowd demos (+1 expert)."""
    T, dense, demo_task, source = [], [], [], []
    for t in range(n_tasks):
        if t in empty_tasks:
            continue
        for k, src in enumerate([0, 0, 1] if experts else [0, 0]):
            s = tr.smooth(_traj(0.01 * (t % 3) + 0.002 * k, turn=0.3 * (t % 2)))
            dense.append(s)
            T.append(tr.resample(s, 15))
            demo_task.append(t)
            source.append(src)
    rng = np.random.default_rng(0)
    return Bundle(
        P=rng.integers(0, 2, size=(n_tasks, 12)).astype(np.float32),
        L=np.eye(n_tasks, 4, dtype=np.float32) + 0.5,
        T=np.array(T),
        demo_task=np.array(demo_task),
        task_fold=np.array([(t // 2) % folds for t in range(n_tasks)]),
        task_manual=np.array([f"m{t // 2}" for t in range(n_tasks)]),
        task_object=np.array([f"o{t // 2}" for t in range(n_tasks)]),
        demo_source=np.array(source),
        T_dense=np.concatenate(dense),
        T_dense_offsets=np.concatenate([[0], np.cumsum([len(d) for d in dense])]),
    )


class Recorder:
    """Predicts the first crowd demo of the lowest training task; records what it saw."""

    name = "recorder"
    requires: frozenset[str] = frozenset()
    seen: list[tuple[np.ndarray, np.ndarray]] = []

    def fit(self, bundle, train_tasks, *, seed):
        self.train = np.asarray(train_tasks)

    def predict(self, bundle, test_tasks):
        Recorder.seen.append((self.train, np.asarray(test_tasks)))
        first = np.flatnonzero((bundle.demo_task == self.train.min()) & (bundle.demo_source == 0))[
            0
        ]
        return np.full(len(test_tasks), first, dtype=np.int64)


def test_splits_keep_objects_apart_and_scores_are_dtw_mt_to_experts() -> None:
    bundle = make_bundle()
    Recorder.seen = []
    ev = evaluate.cross_validate(bundle, {"recorder": Recorder}, folds=3, log=lambda m: None)
    assert len(Recorder.seen) == 3
    for train, test in Recorder.seen:
        assert not set(bundle.task_object[train]) & set(bundle.task_object[test])
        assert len(np.unique(bundle.task_fold[test])) == 1
    res = ev.to_json()
    assert res["folds"] == 3 and res["n_tasks"] == 6 and res["n_demos"] == 18
    assert res["ground_truth"]["expert_tasks"] == 6
    row = res["models"]["recorder"]
    # recompute fold by fold by hand
    dense = bundle.dense_list()
    accs, insts = [], []
    for train, test in Recorder.seen:
        pred = np.flatnonzero((bundle.demo_task == train.min()) & (bundle.demo_source == 0))[0]
        truth = [
            np.flatnonzero((bundle.demo_task == t) & (bundle.demo_source == 1))[0] for t in test
        ]
        vals = [dtw_mt(dense[pred], dense[g]) for g in truth]
        accs.append(np.mean(np.array(vals) < 10))
        insts.append(np.mean(vals))
    assert row["accuracy"]["mean"] == pytest.approx(np.mean(accs))
    assert row["dtw_mt_per_instruction"]["mean"] == pytest.approx(np.mean(insts))
    assert row["dtw_mt_per_instruction"]["std"] == pytest.approx(np.std(insts))
    assert row["dtw_mt_per_manual"] is not None
    assert row["curve"][0] == [0.0, 0.0] and row["curve"][-1][0] == 30.0


def test_ground_truth_is_consensus_without_experts() -> None:
    bundle = make_bundle(experts=False)
    truth = metrics.ground_truth(bundle)
    assert set(truth.kind) == {"crowd_consensus"}
    assert truth.summary()["kind"] == "crowd consensus tau*"


def test_tasks_without_demonstrations_are_left_out_and_counted() -> None:
    bundle = make_bundle(n_tasks=8, folds=2, empty_tasks=(1,))
    Recorder.seen = []
    res = evaluate.cross_validate(bundle, {"recorder": Recorder}, log=lambda m: None).to_json()
    assert res["n_tasks_without_demonstrations"] == 1 and res["n_tasks_scored"] == 7
    assert all(1 not in train and 1 not in test for train, test in Recorder.seen)


def test_a_fold_with_no_task_to_score_fails_before_training() -> None:
    bundle = make_bundle(n_tasks=6, folds=3, empty_tasks=(2, 3))  # object 1 = fold 1, no demo

    class Boom(Recorder):
        def fit(self, bundle, train_tasks, *, seed):
            raise AssertionError("must not train")

    with pytest.raises(ValueError, match="fold 1 .* no task to score"):
        evaluate.cross_validate(bundle, {"boom": Boom}, log=lambda m: None)


def test_more_folds_than_the_bundle_has_is_an_error() -> None:
    with pytest.raises(ValueError, match="only 3 distinct"):
        evaluate.cross_validate(make_bundle(), {"r": Recorder}, folds=5, log=lambda m: None)


def test_folds_are_merged_down_when_asked_for_fewer() -> None:
    Recorder.seen = []
    res = evaluate.cross_validate(make_bundle(), {"r": Recorder}, folds=2, log=lambda m: None)
    assert res.to_json()["folds"] == 2 and res.to_json()["n_tasks_scored"] == 6


def test_models_needing_missing_keys_are_skipped_with_a_reason() -> None:
    class NeedsLabels(Recorder):
        name = "needs_labels"
        requires = frozenset({"task_label"})

    class NeedsExperts(Recorder):
        name = "needs_experts"
        requires = frozenset({"expert_demos"})

    Recorder.seen = []
    res = evaluate.cross_validate(
        make_bundle(experts=False),
        {"needs_labels": NeedsLabels, "needs_experts": NeedsExperts, "recorder": Recorder},
        log=lambda m: None,
    ).to_json()
    assert "task_label" in res["models"]["needs_labels"]["skipped"]
    assert "expert" in res["models"]["needs_experts"]["skipped"]
    assert "accuracy" in res["models"]["recorder"]


def test_a_prediction_outside_the_training_folds_is_refused() -> None:
    class Cheat(Recorder):
        def predict(self, bundle, test_tasks):
            own = [np.flatnonzero(bundle.demo_task == t)[0] for t in test_tasks]
            return np.array(own, dtype=np.int64)

    with pytest.raises(ValueError, match="outside the training folds"):
        evaluate.cross_validate(make_bundle(), {"cheat": Cheat}, log=lambda m: None)


def test_keep_going_reports_a_failing_model_and_runs_the_rest() -> None:
    class Broken(Recorder):
        def fit(self, bundle, train_tasks, *, seed):
            raise RuntimeError("kaput")

    Recorder.seen = []
    res = evaluate.cross_validate(
        make_bundle(),
        {"broken": Broken, "recorder": Recorder},
        keep_going=True,
        log=lambda m: None,
    ).to_json()
    assert "kaput" in res["models"]["broken"]["error"] and "accuracy" in res["models"]["recorder"]


def test_fit_threads_limits_torch_numba_and_blas_then_restores_them() -> None:
    import numba
    import torch
    from threadpoolctl import threadpool_info

    from ml.evaluate import fit_threads
    from tests.ml.test_train import tiny_bundle

    bundle = tiny_bundle()
    before = (torch.get_num_threads(), numba.get_num_threads())
    with fit_threads(bundle, 1):
        assert torch.get_num_threads() == 1 and numba.get_num_threads() == 1
        assert all(pool["num_threads"] == 1 for pool in threadpool_info())
        assert "demo_dtw" in bundle._cache  # computed before the limit
    assert (torch.get_num_threads(), numba.get_num_threads()) == before
