"""Deep multimodal embedding network (paper, Section "Deep Multimodal Embedding", "Model").

Two feed-forward towers map into one joint space R^M (M = ``h3``):

    Phi_P,L(p, l):  p (Np) -> h1p (150) ;  l (Nl) -> h1l (175)
                    h2pl = ReLU(W2p h1p + W2l h1l)  (100)  ->  h3 = ReLU(W3 h2pl)  (50)
    Phi_T(tau):     tau (Ntau = m * 10) -> h1tau (100) -> h2tau (75) -> h3 (50)

Every layer is a ReLU. Similarity is the dot product ``sim(a, b) = a . b`` (paper, "Inference"),
so a library of trajectories can be embedded once and searched with a matrix product
(``ml/index.py``). Layer sizes are the paper's ("Baselines", item 14) and live in
:class:`EmbeddingConfig`.

The trajectory input is the flattened waypoint vector of ``ml/features.py`` (``m`` waypoints x
[3 gripper one-hot, 3 translation, 4 quaternion]), standardised with per-column statistics that
are fitted on the training demonstrations and stored as buffers, so a checkpoint needs nothing
else to embed a raw vector. ``in_mask_p`` / ``in_mask_l`` zero the input columns never seen in
training (a vocabulary word or a voxel that no training task uses), which is the same as fitting
the vocabulary on the training instructions and ignoring unknown words.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import nn


@dataclass
class EmbeddingConfig:
    """Sizes of the embedding network; defaults are the paper's (Section "Baselines", 14)."""

    n_p: int = 2000  # point-cloud input size Np (two 10x10x10 occupancy grids)
    n_l: int = 300  # language input size Nl (vocabulary size of the bag of words)
    n_tau: int = 150  # trajectory input size Ntau (m = 15 waypoints x 10)
    h1_p: int = 150  # N_1,p: first hidden layer on the point cloud
    h1_l: int = 175  # N_1,l: first hidden layer on the language
    h2_pl: int = 100  # N_2,pl: joint point-cloud/language layer
    h1_tau: int = 100  # N_1,tau: first hidden layer on the trajectory
    h2_tau: int = 75  # N_2,tau: second hidden layer on the trajectory
    h3: int = 50  # M: the joint embedding shared by both towers

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            if not isinstance(value, int) or value < 1:
                raise ValueError(f"EmbeddingConfig.{name} must be a positive int, got {value!r}")


class PointLanguageTower(nn.Module):
    """Phi_P,L: (p, l) -> h3. Exposes the intermediate projections used in pre-training."""

    def __init__(self, cfg: EmbeddingConfig) -> None:
        super().__init__()
        self.l1_p = nn.Linear(cfg.n_p, cfg.h1_p)
        self.l1_l = nn.Linear(cfg.n_l, cfg.h1_l)
        self.l2_p = nn.Linear(cfg.h1_p, cfg.h2_pl)  # Phi_P into R^{N_2,pl}
        self.l2_l = nn.Linear(cfg.h1_l, cfg.h2_pl, bias=False)  # Phi_L into R^{N_2,pl}
        self.l3 = nn.Linear(cfg.h2_pl, cfg.h3)
        self.register_buffer("in_mask_p", torch.ones(cfg.n_p))
        self.register_buffer("in_mask_l", torch.ones(cfg.n_l))

    def h1(self, p: torch.Tensor, lang: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """First layers: (B, Np), (B, Nl) -> (B, h1_p), (B, h1_l)."""
        h1p = torch.relu(self.l1_p(p * self.in_mask_p))
        h1l = torch.relu(self.l1_l(lang * self.in_mask_l))
        return h1p, h1l

    def project(self, p: torch.Tensor, lang: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Phi_P(p), Phi_L(l) in R^{N_2,pl} (pre-activation), each (B, h2_pl)."""
        h1p, h1l = self.h1(p, lang)
        return self.l2_p(h1p), self.l2_l(h1l)

    def h2(self, p: torch.Tensor, lang: torch.Tensor) -> torch.Tensor:
        """h2,pl = ReLU(Phi_P(p) + Phi_L(l)): (B, h2_pl)."""
        zp, zl = self.project(p, lang)
        return torch.relu(zp + zl)

    def forward(self, p: torch.Tensor, lang: torch.Tensor) -> torch.Tensor:
        """(B, Np), (B, Nl) -> h3 (B, M)."""
        return torch.relu(self.l3(self.h2(p, lang)))


class TrajectoryTower(nn.Module):
    """Phi_T: tau -> h3, with the standardisation of the raw trajectory vector inside."""

    def __init__(self, cfg: EmbeddingConfig) -> None:
        super().__init__()
        self.l1 = nn.Linear(cfg.n_tau, cfg.h1_tau)
        self.l2 = nn.Linear(cfg.h1_tau, cfg.h2_tau)
        self.l3 = nn.Linear(cfg.h2_tau, cfg.h3)
        self.register_buffer("in_mean", torch.zeros(cfg.n_tau))
        self.register_buffer("in_scale", torch.ones(cfg.n_tau))

    def normalise(self, tau: torch.Tensor) -> torch.Tensor:
        """Raw (B, Ntau) -> standardised (B, Ntau)."""
        return (tau - self.in_mean) * self.in_scale

    def h1(self, tau: torch.Tensor) -> torch.Tensor:
        return torch.relu(self.l1(self.normalise(tau)))

    def project(self, tau: torch.Tensor) -> torch.Tensor:
        """The h2,tau embedding layer before its ReLU, (B, h2_tau): what pre-training compares."""
        return self.l2(self.h1(tau))

    def h2(self, tau: torch.Tensor) -> torch.Tensor:
        """h2,tau: (B, h2_tau)."""
        return torch.relu(self.project(tau))

    def forward(self, tau: torch.Tensor) -> torch.Tensor:
        """(B, Ntau) -> h3 (B, M)."""
        return torch.relu(self.l3(self.h2(tau)))


class EmbeddingNet(nn.Module):
    """Both towers; ``sim(x, tau) = Phi_P,L(x) . Phi_T(tau)``."""

    def __init__(self, cfg: EmbeddingConfig) -> None:
        super().__init__()
        self.cfg = cfg
        self.pl = PointLanguageTower(cfg)
        self.traj = TrajectoryTower(cfg)

    def embed_pl(self, p: torch.Tensor, lang: torch.Tensor) -> torch.Tensor:
        return self.pl(p, lang)

    def embed_traj(self, tau: torch.Tensor) -> torch.Tensor:
        return self.traj(tau)

    def similarity(self, x: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        """Embeddings (B, M) and (K, M) -> (B, K) dot products."""
        return x @ t.T

    def forward(self, p: torch.Tensor, lang: torch.Tensor, tau: torch.Tensor) -> torch.Tensor:
        """(B, Np), (B, Nl), (K, Ntau) -> sim (B, K)."""
        return self.similarity(self.embed_pl(p, lang), self.embed_traj(tau))


def n_parameters(net: nn.Module) -> int:
    """Number of learned parameters (buffers excluded); the paper reports 418,975."""
    return sum(p.numel() for p in net.parameters())
