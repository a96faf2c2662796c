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
    model = DeepScoringModel(multimodal=multimodal, noise_handling=noise)
    test, pred = fit_predict(model, tiny_bundle, seed=1)
    assert mean_dtw(tiny_bundle, test, pred) < CHANCE_LEVEL
    assert (model.thresholds is not None) == noise
    # reproducible with a seed
    again = DeepScoringModel(multimodal=multimodal, noise_handling=noise)
    _, pred2 = fit_predict(again, tiny_bundle, seed=1)
    assert np.array_equal(pred, pred2)
