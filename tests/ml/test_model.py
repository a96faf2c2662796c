"""ml/model.py: layer sizes of the paper, shapes, dot-product similarity, input masks."""

from __future__ import annotations

import pytest
import torch

from ml.model import EmbeddingConfig, EmbeddingNet, n_parameters


def test_paper_sizes_and_shapes() -> None:
    cfg = EmbeddingConfig()
    assert (cfg.h1_p, cfg.h1_l, cfg.h2_pl, cfg.h3) == (150, 175, 100, 50)
    assert (cfg.h1_tau, cfg.h2_tau, cfg.n_tau, cfg.n_p) == (100, 75, 150, 2000)
    net = EmbeddingNet(EmbeddingConfig(n_p=2000, n_l=123))
    p, lang, tau = torch.rand(4, 2000), torch.rand(4, 123), torch.rand(7, 150)
    x, t = net.embed_pl(p, lang), net.embed_traj(tau)
    assert x.shape == (4, 50) and t.shape == (7, 50)
    assert net.pl.h2(p, lang).shape == (4, 100) and net.traj.h2(tau).shape == (7, 75)
    assert (x >= 0).all() and (t >= 0).all()  # ReLU everywhere, h3 included
    sim = net(p, lang, tau)
    assert sim.shape == (4, 7)
    torch.testing.assert_close(sim, x @ t.T)
    # same order of magnitude as the paper's 418,975 parameters
    assert 350_000 < n_parameters(net) < 450_000


def test_masks_zero_unseen_inputs() -> None:
    net = EmbeddingNet(EmbeddingConfig(n_p=10, n_l=4))
    net.pl.in_mask_l[2] = 0.0
    a, b = torch.zeros(1, 4), torch.zeros(1, 4)
    b[0, 2] = 1.0  # an unknown word changes nothing
    p = torch.rand(1, 10)
    torch.testing.assert_close(net.embed_pl(p, a), net.embed_pl(p, b))


def test_config_validates() -> None:
    with pytest.raises(ValueError, match="h3"):
        EmbeddingConfig(h3=0)
