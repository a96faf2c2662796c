"""The loss-augmented hinge stages (paper, "Learning Joint Point-cloud/Language/Trajectory
Model", "Pre-training Joint Point-cloud/Language Model", "Pre-training Trajectory Model").

All three find, per training item and at every step, the *most violating* candidate (the cutting
plane idea of structural SVMs) and take the hinge on it; ``Delta`` is DTW-MT times
``delta_scale``. With ``loss_augmented=False`` (the LMNN-like baseline) the margin is 1 and the
search uses the similarity alone.

h2,pl  l' = argmax_l sim(Phi_P(p_i), Phi_L(l)) + alpha Delta(tau_l, tau*_i)
       L = [Delta(tau*_i, tau_l') + sim(Phi_P(p_i), Phi_L(l')) - sim(Phi_P(p_i), Phi_L(l_i))]_+
h2,tau the duplicated, weight-shared layer: anchor tau_j in T_i,S, positive another member of
       T_i,S, tau' = argmax_{T_i,D} sim(z(tau_j), z(tau)) + alpha Delta(tau_j, tau)
       L = [Delta(tau_j, tau') + sim(z(tau_j), z(tau')) - sim(z(tau_j), z(tau_pos))]_+

Both pre-training stages compare the embedding layers' outputs *before* their ReLU (Phi_P,
Phi_L and z = W2,tau h1,tau + b): with ReLU outputs, the cheapest way to make the dot product of
two dissimilar trajectories small is to switch units off, and units that die there stay dead
through fine-tuning (synthetic benchmark, 3 folds: accuracy 0.74 with ReLU outputs, 0.76
without).
h3     tau' = argmax_{T_i,D} sim(x_i, tau) + alpha Delta(tau_j, tau), for each tau_j in T_i,S
       L = [Delta(tau', tau_j) + sim(x_i, tau') - sim(x_i, tau_j)]_+

The h3 stage keeps the network state with the best held-out score (mean DTW-MT of the top-1
trajectory to each held-out task's consensus) and stops after ``patience`` epochs without a
better one.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch

from ml.model import EmbeddingNet
from ml.training.config import TrainConfig
from ml.training.data import Sets
from ml.training.loop import Bar, minibatches, optimizer

NEG_INF = float("-inf")


@dataclass
class Tensors:
    """The inputs of a fit on the training device."""

    p: torch.Tensor  # (nf, Np) fit tasks
    lang: torch.Tensor  # (nf, Nl)
    tau: torch.Tensor  # (K, Ntau) lib demos, raw vectors
    D_lib: torch.Tensor  # (K, K) scaled Delta between lib demos
    p_val: torch.Tensor  # (nv, Np)
    l_val: torch.Tensor  # (nv, Nl)
    D_val: torch.Tensor  # (K, nv) raw DTW-MT lib demo -> held-out reference
    star: torch.Tensor | None = None  # (nf,) local lib index of each fit task's tau* (-1: none)


def _corrupt(x: torch.Tensor, cfg: TrainConfig) -> torch.Tensor:
    """Masking noise on a training batch of P or L rows (zero each entry with p=input_dropout)."""
    if cfg.input_dropout <= 0.0:
        return x
    return x * (torch.rand_like(x) >= cfg.input_dropout)


def _margin(delta: torch.Tensor, cfg: TrainConfig) -> torch.Tensor:
    return delta if cfg.loss_augmented else torch.ones_like(delta)


def _mine(score: torch.Tensor, allowed: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Argmax of ``score`` (B, K) over ``allowed`` (B, K); also which rows have a candidate."""
    masked = score.masked_fill(~allowed, NEG_INF)
    return masked.argmax(dim=1), allowed.any(dim=1)


def _hinge(values: torch.Tensor, ok: torch.Tensor) -> torch.Tensor:
    if not bool(ok.any()):
        return values.sum() * 0.0
    return torch.relu(values[ok]).mean()


def _run_epochs(
    name: str,
    epochs: int,
    sample: Callable[[np.random.Generator], np.ndarray],
    step: Callable[[np.ndarray], torch.Tensor],
    params: list[torch.nn.Parameter],
    cfg: TrainConfig,
    rng: np.random.Generator,
    bar: Bar,
    validate: Callable[[], float] | None = None,
    net: EmbeddingNet | None = None,
    lr: float | None = None,
) -> dict[str, list[float]]:
    """Generic AdaDelta loop; with ``validate`` it early-stops and restores the best state."""
    opt = optimizer(params, cfg, lr)
    stage = bar.stage(name, epochs)
    losses: list[float] = []
    scores: list[float] = []
    best, best_state, since = float("inf"), None, 0
    for epoch in range(epochs):
        total, count = 0.0, 0
        items = sample(rng)
        for batch in minibatches(len(items), cfg.batch_size, rng):
            idx = items[batch]
            loss = step(idx)
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += float(loss.detach()) * len(idx)
            count += len(idx)
        losses.append(total / max(count, 1))
        extra = ""
        if validate is not None and net is not None and (epoch + 1) % cfg.eval_every == 0:
            score = validate()
            scores.append(score)
            extra = f"val DTW-MT {score:.2f}"
            if score < best - 1e-6:
                best, best_state, since = score, copy.deepcopy(net.state_dict()), 0
            else:
                since += cfg.eval_every
                if since >= cfg.patience:
                    stage.advance(losses[-1], extra)
                    break
        stage.advance(losses[-1], extra)
    stage.finish()
    if best_state is not None and net is not None:
        net.load_state_dict(best_state)
    return {"loss": losses, "val": scores}


def pretrain_pl(
    net: EmbeddingNet,
    t: Tensors,
    sets: Sets,
    cfg: TrainConfig,
    rng: np.random.Generator,
    bar: Bar,
    *,
    validate: bool = False,
) -> dict[str, list[float]]:
    """Pre-train h2,pl (layers 1 and 2 of Phi_P,L) with the most violating language l'.

    With ``validate`` it keeps the epoch with the best held-out score (:func:`_pl_check`)
    instead of the last one (synthetic benchmark, 5 folds x 3 seeds: ``ours`` accuracy 0.754 ->
    0.772 on average; the h3 fine-tuning after a full-length stage overfits sooner)."""
    pl = net.pl
    items = np.flatnonzero(sets.has_demo)
    if len(items) < 2 or cfg.pretrain_epochs == 0:
        return {"loss": [], "val": []}
    device = t.p.device
    delta = torch.as_tensor(sets.task_delta * cfg.delta_scale, device=device)
    cand = torch.as_tensor(sets.has_demo, device=device)

    def step(idx: np.ndarray) -> torch.Tensor:
        ti = torch.as_tensor(items[idx], device=device)
        zp, zl_i = pl.project(_corrupt(t.p[ti], cfg), _corrupt(t.lang[ti], cfg))  # (B, N2)
        with torch.no_grad():
            _, zl_all = pl.project(t.p, t.lang)  # (nf, N2); only the language half is used
            score = zp @ zl_all.T + (cfg.alpha * delta[ti] if cfg.loss_augmented else 0.0)
            allowed = cand[None, :].expand(len(ti), -1).clone()
            allowed[torch.arange(len(ti)), ti] = False
            k, ok = _mine(score, allowed)
        _, zl_neg = pl.project(t.p[k], t.lang[k])
        values = _margin(delta[ti, k], cfg) + (zp * zl_neg).sum(1) - (zp * zl_i).sum(1)
        return _hinge(values, ok)

    params = [
        *pl.l1_p.parameters(),
        *pl.l1_l.parameters(),
        *pl.l2_p.parameters(),
        *pl.l2_l.parameters(),
    ]
    every = np.arange(len(items))
    return _run_epochs(
        "pre-train h2,pl",
        cfg.pretrain_epochs,
        lambda r: every,
        step,
        params,
        cfg,
        rng,
        bar,
        _pl_check(net, t, sets) if validate else None,
        net,
    )


def _pl_check(net: EmbeddingNet, t: Tensors, sets: Sets) -> Callable[[], float] | None:
    """Held-out score of h2,pl alone: each held-out point-cloud picks the fit task whose
    language is most similar (Phi_P . Phi_L), scored by the DTW-MT of that task's tau* to the
    held-out reference (the h3 score with the fit task's consensus as its transfer)."""
    if t.star is None or len(t.p_val) == 0:
        return None
    ok = sets.has_demo & (t.star.cpu().numpy() >= 0)
    if not ok.any():
        return None
    cand = torch.as_tensor(ok, device=t.p.device)
    star = t.star.clamp(min=0)

    def check() -> float:
        with torch.no_grad():
            zp, _ = net.pl.project(t.p_val, t.l_val)
            _, zl = net.pl.project(t.p, t.lang)
            best = (zp @ zl.T).masked_fill(~cand[None, :], NEG_INF).argmax(dim=1)
            cols = torch.arange(len(best), device=best.device)
            return float(t.D_val[star[best], cols].mean())

    return check


def pretrain_tau(
    net: EmbeddingNet, t: Tensors, sets: Sets, cfg: TrainConfig, rng: np.random.Generator, bar: Bar
) -> dict[str, list[float]]:
    """Pre-train h2,tau with the duplicated weight-shared layer and the most violating tau'."""
    tr = net.traj
    n_items = len(sets.item_task)
    if n_items == 0 or cfg.pretrain_tau_epochs == 0:
        return {"loss": [], "val": []}
    device = t.p.device
    dissimilar = torch.as_tensor(sets.dissimilar, device=device)
    item_task = torch.as_tensor(sets.item_task, device=device)
    item_demo = torch.as_tensor(sets.item_demo, device=device)
    starts = np.searchsorted(sets.item_task, np.arange(len(sets.has_demo) + 1))
    positive = np.zeros(n_items, dtype=np.int64)  # redrawn every epoch

    def sample(r: np.random.Generator) -> np.ndarray:
        # a random positive from T_i,S for every item: another (or the same) member of its row
        lo, hi = starts[sets.item_task], starts[sets.item_task + 1]
        positive[:] = sets.item_demo[lo + (r.random(n_items) * (hi - lo)).astype(np.int64)]
        return sets.sample_items(r, cfg.items_per_task)

    def step(idx: np.ndarray) -> torch.Tensor:
        it = torch.as_tensor(idx, device=device)
        ti, a = item_task[it], item_demo[it]
        pos = torch.as_tensor(positive[idx], device=device)
        h_a = tr.project(t.tau[a])
        with torch.no_grad():
            h_all = tr.project(t.tau)
            score = h_a @ h_all.T + (cfg.alpha * t.D_lib[a] if cfg.loss_augmented else 0.0)
            k, ok = _mine(score, dissimilar[ti])
        h_pos, h_neg = tr.project(t.tau[pos]), tr.project(t.tau[k])
        values = _margin(t.D_lib[a, k], cfg) + (h_a * h_neg).sum(1) - (h_a * h_pos).sum(1)
        return _hinge(values, ok)

    params = [*tr.l1.parameters(), *tr.l2.parameters()]
    return _run_epochs(
        "pre-train h2,tau", cfg.pretrain_tau_epochs, sample, step, params, cfg, rng, bar
    )


def validation_score(net: EmbeddingNet, t: Tensors, keep: torch.Tensor | None = None) -> float:
    """Mean DTW-MT from each held-out task's top-1 lib demo to its consensus reference.

    ``keep`` (K,) bool restricts the candidates (the trusted library)."""
    with torch.no_grad():
        x = net.embed_pl(t.p_val, t.l_val)
        e = net.embed_traj(t.tau)
        score = x @ e.T
        if keep is not None:
            score = score.masked_fill(~keep[None, :], NEG_INF)
        best = score.argmax(dim=1)  # (nv,)
        return float(t.D_val[best, torch.arange(len(best), device=best.device)].mean())


def library_mask(sets: Sets, cfg: TrainConfig, device: torch.device) -> torch.Tensor | None:
    """The lib demos a prediction may return: the trusted ones with noise handling."""
    if cfg.library == "trusted" and cfg.noise_handling:
        return torch.as_tensor(sets.trusted, device=device)
    return None


def finetune(
    net: EmbeddingNet,
    t: Tensors,
    sets: Sets,
    cfg: TrainConfig,
    rng: np.random.Generator,
    bar: Bar,
    *,
    validate: bool,
) -> dict[str, list[float]]:
    """Fine-tune every layer on the h3 hinge with the most violating tau' in T_i,D."""
    n_items = len(sets.item_task)
    if n_items == 0:
        raise ValueError("no (task, similar demonstration) pair to train on")
    device = t.p.device
    dissimilar = torch.as_tensor(sets.dissimilar, device=device)
    item_task = torch.as_tensor(sets.item_task, device=device)
    item_demo = torch.as_tensor(sets.item_demo, device=device)

    def step(idx: np.ndarray) -> torch.Tensor:
        it = torch.as_tensor(idx, device=device)
        ti, j = item_task[it], item_demo[it]
        x = net.embed_pl(_corrupt(t.p[ti], cfg), _corrupt(t.lang[ti], cfg))  # (B, M)
        with torch.no_grad():
            e_all = net.embed_traj(t.tau)  # (K, M)
            score = x @ e_all.T + (cfg.alpha * t.D_lib[j] if cfg.loss_augmented else 0.0)
            k, ok = _mine(score, dissimilar[ti])
        e_pos, e_neg = net.embed_traj(t.tau[j]), net.embed_traj(t.tau[k])
        values = _margin(t.D_lib[k, j], cfg) + (x * e_neg).sum(1) - (x * e_pos).sum(1)
        return _hinge(values, ok)

    keep = library_mask(sets, cfg, device)
    check = (lambda: validation_score(net, t, keep)) if validate else None

    def sample(r: np.random.Generator) -> np.ndarray:
        return sets.sample_items(r, cfg.items_per_task)

    return _run_epochs(
        "fine-tune h3",
        cfg.finetune_epochs,
        sample,
        step,
        list(net.parameters()),
        cfg,
        rng,
        bar,
        check,
        net,
        cfg.finetune_lr,
    )
