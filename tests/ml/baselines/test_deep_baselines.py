"""The four deep scoring baselines without embedding on the tiny bundle."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from baseline_checks import CHANCE_LEVEL, fit_predict, mean_dtw

from ml.baselines.deep import DeepScoringModel
from ml.baselines.deep_nets import ConcatScorer, MultimodalScorer, score_all, score_pairs


@pytest.mark.parametrize("cls", [ConcatScorer, MultimodalScorer])
def test_score_all_equals_scoring_each_triple(cls) -> None:
    torch.manual_seed(0)
    net = cls(20, 7, 30)
    p, lang, tau = torch.rand(3, 20), torch.rand(3, 7), torch.rand(5, 30)
    full = score_all(net, p, lang, tau, chunk=2)
    rows = torch.arange(3).repeat_interleave(5)
    cols = torch.arange(5).repeat(3)
    each = score_pairs(net, p[rows], lang[rows], tau[cols]).reshape(3, 5)
    assert torch.allclose(full, each, atol=1e-6)


@pytest.mark.parametrize("multimodal", [False, True])
@pytest.mark.parametrize("noise", [False, True])
def test_deep_baseline_learns_the_families(tiny_bundle, multimodal: bool, noise: bool) -> None:
    model = DeepScoringModel(multimodal=multimodal, noise_handling=noise, max_epochs=20)
    test, pred = fit_predict(model, tiny_bundle, seed=1)
    assert mean_dtw(tiny_bundle, test, pred) < CHANCE_LEVEL
    assert (model.thresholds is not None) == noise


def test_deep_baseline_is_reproducible_with_a_seed(tiny_bundle) -> None:
    runs = []
    for _ in range(2):
        model = DeepScoringModel(multimodal=True, noise_handling=False, max_epochs=6)
        runs.append(fit_predict(model, tiny_bundle, seed=5)[1])
    assert np.array_equal(runs[0], runs[1])


def test_max_epochs_must_be_positive() -> None:
    with pytest.raises(ValueError, match="max_epochs"):
        DeepScoringModel(multimodal=True, noise_handling=True, max_epochs=0)
