"""Scoring networks of the deep baselines without embedding (paper, "Baselines" 7 and 8).

Both map a triple (p, l, tau) to one score, "does this trajectory match this point-cloud /
language pair?" (paper, "Deep Multimodal Embedding"), so inference must run the network on the
query paired with *every* library trajectory.

* :class:`ConcatScorer` ("Deep Network without Embedding"): the three inputs concatenated, three
  hidden ReLU layers (250, 150, 50), one output.
* :class:`MultimodalScorer` ("Deep Multimodal Network without Embedding", Sung et al. ISRR
  2015, the paper's Fig. 9): h1 per modality (150 for p, 175 for l, 100 for tau, the sizes our
  model uses), h2 (100) relating the input (p, l) to the output tau, h3 (50) over all, one
  output.

The first layer that sees trajectory units is affine in its inputs, so its pre-activation is
written as (query part) + (trajectory part); ``score_all`` uses that to score a batch of queries
against K trajectories without copying the query K times. The result is the same network
function, evaluated exactly.
"""

from __future__ import annotations

import torch
from torch import nn


class ConcatScorer(nn.Module):
    """MLP over concat(p, l, tau) -> score; hidden sizes ``hidden``."""

    def __init__(
        self, n_p: int, n_l: int, n_tau: int, hidden: tuple[int, int, int] = (250, 150, 50)
    ):
        super().__init__()
        self.in_x = nn.Linear(n_p + n_l, hidden[0])  # rows of W1 that see (p, l)
        self.in_tau = nn.Linear(n_tau, hidden[0], bias=False)  # rows of W1 that see tau
        self.rest = nn.Sequential(
            nn.ReLU(),
            nn.Linear(hidden[0], hidden[1]),
            nn.ReLU(),
            nn.Linear(hidden[1], hidden[2]),
            nn.ReLU(),
            nn.Linear(hidden[2], 1),
        )

    def query(self, p: torch.Tensor, lang: torch.Tensor) -> torch.Tensor:
        """(B, Np), (B, Nl) -> (B, H1) query half of the first pre-activation."""
        return self.in_x(torch.cat([p, lang], dim=1))

    def library(self, tau: torch.Tensor) -> torch.Tensor:
        """(K, Ntau) -> (K, H1) trajectory half of the first pre-activation."""
        return self.in_tau(tau)

    def head(self, z: torch.Tensor) -> torch.Tensor:
        """First pre-activation (..., H1) -> score (...)."""
        return self.rest(z).squeeze(-1)


class MultimodalScorer(nn.Module):
    """ISRR 2015 network: per-modality h1, h2 relating (p, l) to tau, h3, score."""

    def __init__(
        self,
        n_p: int,
        n_l: int,
        n_tau: int,
        h1: tuple[int, int, int] = (150, 175, 100),
        h2: int = 100,
        h3: int = 50,
    ):
        super().__init__()
        self.h1_p = nn.Linear(n_p, h1[0])
        self.h1_l = nn.Linear(n_l, h1[1])
        self.h1_tau = nn.Linear(n_tau, h1[2])
        self.h2_x = nn.Linear(h1[0] + h1[1], h2)  # h2 rows that see h1 of (p, l)
        self.h2_tau = nn.Linear(h1[2], h2, bias=False)  # h2 rows that see h1 of tau
        self.rest = nn.Sequential(nn.ReLU(), nn.Linear(h2, h3), nn.ReLU(), nn.Linear(h3, 1))

    def query(self, p: torch.Tensor, lang: torch.Tensor) -> torch.Tensor:
        """(B, Np), (B, Nl) -> (B, h2) query half of the h2 pre-activation."""
        h = torch.cat([torch.relu(self.h1_p(p)), torch.relu(self.h1_l(lang))], dim=1)
        return self.h2_x(h)

    def library(self, tau: torch.Tensor) -> torch.Tensor:
        """(K, Ntau) -> (K, h2) trajectory half of the h2 pre-activation."""
        return self.h2_tau(torch.relu(self.h1_tau(tau)))

    def head(self, z: torch.Tensor) -> torch.Tensor:
        return self.rest(z).squeeze(-1)


Scorer = ConcatScorer | MultimodalScorer


def score_pairs(
    net: Scorer, p: torch.Tensor, lang: torch.Tensor, tau: torch.Tensor
) -> torch.Tensor:
    """Scores (B,) of B triples (row b of each input)."""
    return net.head(net.query(p, lang) + net.library(tau))


def score_all(
    net: Scorer, p: torch.Tensor, lang: torch.Tensor, tau: torch.Tensor, *, chunk: int = 64
) -> torch.Tensor:
    """Scores (B, K) of every query (p_b, l_b) with every trajectory tau_k."""
    lib = net.library(tau)  # (K, H)
    out = []
    for start in range(0, len(p), chunk):
        q = net.query(p[start : start + chunk], lang[start : start + chunk])  # (b, H)
        out.append(net.head(q[:, None, :] + lib[None, :, :]))  # (b, K)
    return torch.cat(out) if out else torch.zeros(0, len(tau))
