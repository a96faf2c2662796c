"""Structured SVM and latent SSVM + kinematic structure on the tiny bundle."""

from __future__ import annotations

import numpy as np
import pytest
from baseline_checks import CHANCE_LEVEL, fit_predict, mean_dtw

from ml.baselines import cutting_plane
from ml.baselines import ssvm_features as sf
from ml.baselines.ssvm import StructuredSVMModel


def test_dual_projection_stays_feasible() -> None:
    rng = np.random.default_rng(0)
    for _ in range(20):
        a = cutting_plane._project(rng.normal(size=6) * 3, 1.5)
        assert (a >= 0).all() and a.sum() <= 1.5 + 1e-9


def test_cutting_plane_separates_a_toy_problem() -> None:
    # two candidates per example; feature of the label is +x, of the wrong one -x: w . x > 0
    x = np.array([[1.0, 0.5], [0.8, -0.2], [1.2, 0.1]])

    def oracle(w: np.ndarray):
        wrong = -x
        g = (x - wrong).mean(0)
        viol = 1.0 + wrong @ w - x @ w  # loss 1 on the wrong candidate
        pick = viol > 0
        g = ((x - wrong) * pick[:, None]).mean(0)
        return g, float(pick.mean())

    w, n = cutting_plane.train(oracle, 2, C=10.0)
    assert (x @ w - (-x) @ w >= 1.0 - 0.05).all() and n >= 1


def test_kinematic_features_see_rotation_and_translation(tiny_bundle) -> None:
    types, axes, centres = sf.latent_candidates(tiny_bundle.P)
    assert len(types) == 10 and axes.shape == (10, 3)
    pcells = sf.part_cells(tiny_bundle.P)
    demos = np.arange(tiny_bundle.n_demos)
    kin = sf.kinematic_features(
        tiny_bundle.T, pcells, tiny_bundle.demo_task, demos, types, axes, centres
    )
    assert kin.shape == (tiny_bundle.n_demos, 10, sf.N_KIN) and np.isfinite(kin).all()
    # 'turn' demos (rotation about x) align with the revolute x-axis hypothesis (z = 1)
    turn = np.flatnonzero(tiny_bundle.task_label[tiny_bundle.demo_task] == "turn")
    push = np.flatnonzero(tiny_bundle.task_label[tiny_bundle.demo_task] == "push")
    assert kin[turn[0], 1, 2] > 0.9
    assert kin[turn[0], 1, 1] > kin[push[0], 1, 1]


@pytest.mark.parametrize("latent", [False, True])
def test_structured_svm_beats_chance(tiny_bundle, latent: bool) -> None:
    model = StructuredSVMModel(latent=latent)
    test, pred = fit_predict(model, tiny_bundle)
    assert model.w is not None and np.isfinite(model.w).all()
    assert mean_dtw(tiny_bundle, test, pred) < CHANCE_LEVEL
