"""chance, part_classifier, tasksim_random, tasksim_weights on the tiny bundle."""

from __future__ import annotations

import numpy as np
import pytest
from baseline_checks import CHANCE_LEVEL, fit_predict, mean_dtw
from tiny_bundle import make_tiny_bundle

from ml import evaluate
from ml.baselines import REGISTRY, select
from ml.baselines.chance import ChanceModel
from ml.baselines.occupancy import points
from ml.baselines.part_classifier import PartClassifierModel, shape_features
from ml.baselines.tasksim import TaskSimilarityModel, mutual_distance


def test_chance_is_seeded_and_uses_training_crowd_demos(tiny_bundle) -> None:
    _, a = fit_predict(ChanceModel(), tiny_bundle, seed=3)
    _, b = fit_predict(ChanceModel(), tiny_bundle, seed=3)
    _, c = fit_predict(ChanceModel(), tiny_bundle, seed=4)
    assert np.array_equal(a, b) and not np.array_equal(a, c)


@pytest.mark.parametrize("weights", [False, True])
def test_tasksim_transfers_from_a_similar_task(tiny_bundle, weights: bool) -> None:
    model = TaskSimilarityModel(weights=weights)
    test, pred = fit_predict(model, tiny_bundle)
    assert model.lam in (0.0, 0.25, 0.5, 0.75, 1.0)
    assert mean_dtw(tiny_bundle, test, pred) < CHANCE_LEVEL


def test_tasksim_weights_picks_the_consensus_demo(tiny_bundle) -> None:
    model = TaskSimilarityModel(weights=True)
    _, pred = fit_predict(model, tiny_bundle)
    # each task has two good crowd demos and one of another family: never the odd one out
    for d in pred:
        members = np.flatnonzero(
            (tiny_bundle.demo_task == tiny_bundle.demo_task[d]) & (tiny_bundle.demo_source == 0)
        )
        assert d != members[2]


def test_icp_distance_is_zero_for_the_same_cloud_and_grows_with_shift(tiny_bundle) -> None:
    pts = points(tiny_bundle.P[0])
    assert mutual_distance(pts, pts) == pytest.approx(0.0, abs=1e-9)
    other = points(tiny_bundle.P[1])
    assert mutual_distance(pts, other) > 0.0


def test_part_classifier_features_and_transfer(tiny_bundle) -> None:
    feats = shape_features(tiny_bundle.P)
    assert feats.shape[0] == tiny_bundle.n_tasks and np.all(np.isfinite(feats))
    model = PartClassifierModel()
    test, pred = fit_predict(model, tiny_bundle)
    labels = model.classify(tiny_bundle, test)
    assert np.mean(labels == tiny_bundle.task_label[test]) >= 0.75
    assert mean_dtw(tiny_bundle, test, pred) < CHANCE_LEVEL


def test_part_classifier_is_skipped_without_labels() -> None:
    bundle = make_tiny_bundle(labels=False)
    reason = evaluate.skip_reason(PartClassifierModel(), bundle)
    assert reason is not None and "label" in reason


def test_registry_has_every_table_1_row_and_select_rejects_unknowns() -> None:
    for name in (
        "chance",
        "part_classifier",
        "ssvm",
        "lssvm_kinematic",
        "tasksim_random",
        "tasksim_weights",
        "deep_no_embedding",
        "deep_no_embedding_noise",
        "deep_multimodal_no_embedding",
        "deep_multimodal_no_embedding_noise",
        "ours",
    ):
        assert name in REGISTRY
        assert REGISTRY[name]().name == name
    assert list(select("chance,ssvm")) == ["chance", "ssvm"]
    with pytest.raises(ValueError, match="unknown model"):
        select("chance,nonsense")
