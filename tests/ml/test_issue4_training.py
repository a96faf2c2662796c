"""Issue 4, item 4 and "Done when": every training stage on tiny data, one at a time.

For each stage of the paper's "Learning Joint Point-cloud/Language/Trajectory Model" (sparse
de-noising auto-encoders of the first layers, h2,pl pre-training with the most violating
language, h2,tau pre-training with the duplicated weight-shared layer, h3 fine-tuning) this
checks that

* it trains exactly the layers it is meant to (the others stay bit-for-bit as they were),
* the embeddings it produces have the paper's sizes (h2,pl 100, h2,tau 75, h3 50),
* it is reproducible with a seed and depends on it.

The loss-goes-down checks of the same stages are in tests/ml/test_train.py.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
import torch

from ml.training import data as fitdata
from ml.training import embedding, sda
from ml.training.loop import Bar
from tests.ml.test_train import (
    _one_thread,  # noqa: F401  (autouse: one torch thread)
    _setup,
    quick,
)

CFG = quick(sda_epochs=3, pretrain_epochs=4, pretrain_tau_epochs=4, finetune_epochs=4)


def _sda(net: Any, t: Any, sets: Any, rng: np.random.Generator, seed: int) -> Any:
    gen = torch.Generator().manual_seed(seed)
    return sda.pretrain(net, t.p, t.lang, t.tau, CFG, rng, gen, Bar(None), stacked=False)


def _sda_stacked(net: Any, t: Any, sets: Any, rng: np.random.Generator, seed: int) -> Any:
    gen = torch.Generator().manual_seed(seed)
    return sda.pretrain(net, t.p, t.lang, t.tau, CFG, rng, gen, Bar(None), stacked=True)


def _pl(net: Any, t: Any, sets: Any, rng: np.random.Generator, seed: int) -> Any:
    return embedding.pretrain_pl(net, t, sets, CFG, rng, Bar(None))


def _tau(net: Any, t: Any, sets: Any, rng: np.random.Generator, seed: int) -> Any:
    return embedding.pretrain_tau(net, t, sets, CFG, rng, Bar(None))


def _h3(net: Any, t: Any, sets: Any, rng: np.random.Generator, seed: int) -> Any:
    return embedding.finetune(net, t, sets, CFG, rng, Bar(None), validate=False)


Stage = Callable[..., Any]
# stage -> (function, the parameter-name prefixes it trains)
STAGES: dict[str, tuple[Stage, tuple[str, ...]]] = {
    "sda": (_sda, ("pl.l1_p.", "pl.l1_l.", "traj.l1.")),
    "sda_stacked": (
        _sda_stacked,
        ("pl.l1_p.", "pl.l1_l.", "traj.l1.", "pl.l2_p.", "pl.l2_l.", "traj.l2."),
    ),
    "h2_pl": (_pl, ("pl.l1_p.", "pl.l1_l.", "pl.l2_p.", "pl.l2_l.")),
    "h2_tau": (_tau, ("traj.l1.", "traj.l2.")),
    "h3": (_h3, ("pl.", "traj.")),
}


def _run(stage: str, seed: int) -> tuple[dict[str, torch.Tensor], dict[str, torch.Tensor], Any]:
    """The same tiny setup and initial network every time; one stage run with its random
    choices (minibatch order, corruption, sampled items) seeded by ``seed``.
    Returns (state before, state after, (net, tensors))."""
    fn, _ = STAGES[stage]
    _, data, net, t, _ = _setup(CFG, seed=0)
    sets = fitdata.make_sets(data, CFG, 5.0, 10.0)
    before = {k: v.clone() for k, v in net.state_dict().items()}
    torch.manual_seed(seed)
    fn(net, t, sets, np.random.default_rng(seed), seed)
    return before, net.state_dict(), (net, t)


@pytest.mark.parametrize("stage", list(STAGES))
def test_stage_trains_its_own_layers_only(stage: str) -> None:
    before, after, _ = _run(stage, seed=0)
    trained = STAGES[stage][1]
    weights = [k for k in before if k.endswith((".weight", ".bias"))]
    changed = {k for k in weights if not torch.equal(before[k], after[k])}
    for k in weights:
        if k.startswith(trained):
            assert k in changed, f"{stage} did not train {k}"
        else:
            assert k not in changed, f"{stage} changed {k}, which it must leave alone"
    # the input masks and trajectory statistics are never trained
    for k in before:
        if not k.endswith((".weight", ".bias")):
            assert torch.equal(before[k], after[k]), k


@pytest.mark.parametrize("stage", list(STAGES))
def test_stage_is_reproducible_with_a_seed(stage: str) -> None:
    start, a, _ = _run(stage, seed=0)
    _, b, _ = _run(stage, seed=0)
    start_c, c, _ = _run(stage, seed=1)
    assert all(torch.equal(start[k], start_c[k]) for k in start)  # same initial network
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert not all(torch.equal(a[k], c[k]) for k in a)  # the stage's own seed matters


def test_stage_outputs_have_the_paper_s_sizes() -> None:
    _, _, (net, t) = _run("h3", seed=0)
    with torch.no_grad():
        assert net.pl.h2(t.p, t.lang).shape == (len(t.p), 100)  # h2,pl
        assert net.traj.h2(t.tau).shape == (len(t.tau), 75)  # h2,tau
        x, e = net.embed_pl(t.p, t.lang), net.embed_traj(t.tau)
    assert x.shape == (len(t.p), 50) and e.shape == (len(t.tau), 50)  # h3
    assert net(t.p, t.lang, t.tau).shape == (len(t.p), len(t.tau))  # dot-product similarity


def test_stage_histories_have_one_loss_per_epoch() -> None:
    _, data, net, t, rng = _setup(CFG)
    sets = fitdata.make_sets(data, CFG, 5.0, 10.0)
    hist = _sda_stacked(net, t, sets, rng, 0)
    assert {k: len(v) for k, v in hist.items()} == {
        "p1": 3,
        "l1": 3,
        "tau1": 3,
        "pl2": 3,
        "tau2": 3,
    }
    assert len(_pl(net, t, sets, rng, 0)["loss"]) == 4
    assert len(_tau(net, t, sets, rng, 0)["loss"]) == 4
    assert len(_h3(net, t, sets, rng, 0)["loss"]) == 4
    for v in hist.values():
        assert all(np.isfinite(v))
