"""Sparse de-noising auto-encoder pre-training (paper, "Pre-training Joint Point-cloud/Language
Model", first step; Vincent et al. 2008, Zeiler et al. 2013).

Each layer is trained as a tied-weight auto-encoder: the input is corrupted with masking noise
(each entry zeroed with probability ``sda_corruption``), encoded by the layer and its ReLU,
decoded with the transposed weights plus a decoder bias, and the clean input is reconstructed
(cross-entropy for the binary occupancy and bag-of-words inputs, squared error otherwise),
with an L1 penalty ``sda_sparsity`` on the hidden code that keeps it sparse.

``ours`` pre-trains the first layers (h1,p, h1,l, h1,tau) this way; ``ours_sda`` (Table 1,
"Our Model with SDA") stacks a second auto-encoder on them for h2,pl and h2,tau instead of the
metric pre-training.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from ml.model import EmbeddingNet
from ml.training.config import TrainConfig
from ml.training.loop import Bar, minibatches, optimizer


def _autoencode(
    encoders: Sequence[nn.Linear],
    inputs: Sequence[torch.Tensor],
    binary: Sequence[bool],
    cfg: TrainConfig,
    rng: np.random.Generator,
    bar: Bar,
    name: str,
    gen: torch.Generator,
) -> list[float]:
    """Train ``encoders`` (summed into one code) to reconstruct their clean ``inputs``."""
    n = inputs[0].shape[0]
    if n == 0 or cfg.sda_epochs == 0:
        return []
    device = inputs[0].device
    dec_bias = [torch.zeros(x.shape[1], device=device, requires_grad=True) for x in inputs]
    params: list[torch.Tensor] = [p for e in encoders for p in e.parameters()] + dec_bias
    opt = optimizer(params, cfg)
    stage = bar.stage(name, cfg.sda_epochs)
    history = []
    for _ in range(cfg.sda_epochs):
        total, count = 0.0, 0
        for idx in minibatches(n, cfg.batch_size, rng):
            batch = [x[torch.as_tensor(idx, device=device)] for x in inputs]
            keep = [
                torch.rand(x.shape, generator=gen).to(device) >= cfg.sda_corruption for x in batch
            ]
            noisy = [x * k for x, k in zip(batch, keep, strict=True)]
            code = torch.relu(sum(e(x) for e, x in zip(encoders, noisy, strict=True)))
            loss = cfg.sda_sparsity * code.abs().sum(dim=1).mean()
            for e, x, b, is_bin in zip(encoders, batch, dec_bias, binary, strict=True):
                recon = F.linear(code, e.weight.T, b)
                if is_bin:
                    err = F.binary_cross_entropy_with_logits(recon, x, reduction="sum")
                else:
                    err = F.mse_loss(recon, x, reduction="sum")
                loss = loss + err / len(x)
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += float(loss.detach()) * len(idx)
            count += len(idx)
        history.append(total / count)
        stage.advance(history[-1])
    stage.finish()
    return history


def pretrain(
    net: EmbeddingNet,
    p: torch.Tensor,
    lang: torch.Tensor,
    tau: torch.Tensor,
    cfg: TrainConfig,
    rng: np.random.Generator,
    gen: torch.Generator,
    bar: Bar,
    *,
    stacked: bool,
) -> dict[str, list[float]]:
    """Auto-encoder pre-training; ``p`` (n, Np), ``lang`` (n, Nl) masked, ``tau`` (K, Ntau) raw.

    Returns the mean loss per epoch of each auto-encoder (keys ``p1``, ``l1``, ``tau1`` and,
    when ``stacked``, ``pl2``, ``tau2``).
    """
    pl, tr = net.pl, net.traj
    p = p * pl.in_mask_p
    lang = lang * pl.in_mask_l
    tau_n = tr.normalise(tau)
    run: Callable[..., list[float]] = _autoencode
    hist = {
        "p1": run([pl.l1_p], [p], [True], cfg, rng, bar, "SDA h1,p", gen),
        "l1": run([pl.l1_l], [lang], [True], cfg, rng, bar, "SDA h1,l", gen),
        "tau1": run([tr.l1], [tau_n], [False], cfg, rng, bar, "SDA h1,tau", gen),
    }
    if stacked:
        with torch.no_grad():
            h1p, h1l = pl.h1(p, lang)
            h1t = tr.h1(tau)
        hist["pl2"] = run(
            [pl.l2_p, pl.l2_l], [h1p, h1l], [False, False], cfg, rng, bar, "SDA h2,pl", gen
        )
        hist["tau2"] = run([tr.l2], [h1t], [False], cfg, rng, bar, "SDA h2,tau", gen)
    return hist
