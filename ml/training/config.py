"""Training configuration (paper, "Learning Joint Point-cloud/Language/Trajectory Model").

One documented dataclass; the named variants of Table 1 (ml/train.py ``VARIANTS``) are
instances that differ in a few fields.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

PRETRAIN_MODES = ("ours", "sda", "none")
TRAIN_SOURCES = ("crowd", "expert", "all")


@dataclass
class TrainConfig:
    """Every knob of a fit. Distances (``t_s``, ``t_d``, thresholds) are DTW-MT units."""

    # what to learn from
    pretrain: str = "ours"  # "ours": SDA on h1 then metric pre-training of h2,pl and h2,tau;
    #                         "sda": stacked de-noising auto-encoders for h1 and h2; "none"
    noise_handling: bool = True  # T_S / T_D from the crowd consensus tau* (Sec. "Label Noise")
    loss_augmented: bool = True  # False: LMNN-like constant margin 1 and no alpha*Delta mining
    train_sources: str = "crowd"  # which demonstrations train and form the library
    thresholds: tuple[tuple[float, float], ...] = ((5.0, 10.0), (7.5, 15.0))  # (t_S, t_D) tried
    alpha: float = 1.0  # weight of Delta in the most-violating search (argmax sim + alpha*Delta)
    delta_scale: float = 0.1  # Delta (DTW-MT) -> margin units; 1 margin unit = 10 DTW-MT
    # optimisation (AdaDelta, Zeiler 2012, as in the paper)
    lr: float = 1.0
    finetune_lr: float | None = None  # AdaDelta lr of the h3 fine-tuning (None: ``lr``)
    rho: float = 0.95
    eps: float = 1e-6
    weight_decay: float = 1e-5
    batch_size: int = 64
    input_dropout: float = 0.0  # masking noise on P and L while training the hinge stages
    items_per_task: int = 4  # (task, similar demo) items drawn per task and epoch; 0: all
    sda_epochs: int = 15  # per auto-encoder
    sda_corruption: float = 0.2  # masking-noise probability of the de-noising auto-encoders
    sda_sparsity: float = 1e-3  # L1 weight on the hidden activations
    pretrain_epochs: int = 80  # h2,pl metric pre-training, at most (its best epoch is kept)
    pretrain_tau_epochs: int = 10  # h2,tau metric pre-training (10 and 40 score the same)
    pretrain_rescale: bool = True  # before fine-tuning, scale every pre-trained layer back to
    #                                its initial weight norm (directions kept; ml/train.py)
    finetune_epochs: int = 80  # h3 fine-tuning, at most
    patience: int = 16  # epochs without a better validation score before stopping
    eval_every: int = 2  # epochs between validation scores
    val_fraction: float = 0.1  # of the training tasks (grouped by object), for early stopping
    min_val_tasks: int = 3  # below this many held-out tasks, no early stopping
    library: str = "trusted"  # "trusted": with noise handling, only demos within t_S of their
    #                           own task's tau* (the noisy ones are never transferred); "all"
    device: str = "auto"  # "auto" (CUDA when present), "cpu", "cuda"
    quiet: bool = False  # no progress bar
    threads: int = 1  # torch CPU threads during a fit (small matrices: 1 is fastest); 0: default
    net: dict[str, int] = field(default_factory=dict)  # EmbeddingConfig overrides (sizes)

    def __post_init__(self) -> None:
        if self.pretrain not in PRETRAIN_MODES:
            raise ValueError(f"pretrain must be one of {PRETRAIN_MODES}, got {self.pretrain!r}")
        if self.train_sources not in TRAIN_SOURCES:
            raise ValueError(f"train_sources must be one of {TRAIN_SOURCES}")
        if self.library not in ("all", "trusted"):
            raise ValueError("library must be 'all' or 'trusted'")
        if not self.thresholds:
            raise ValueError("thresholds needs at least one (t_S, t_D) pair")
        for ts, td in self.thresholds:
            if not 0 < ts <= td:
                raise ValueError(f"need 0 < t_S <= t_D, got ({ts}, {td})")
        for name in ("batch_size", "finetune_epochs", "patience", "eval_every"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1")
        if not 0.0 <= self.val_fraction < 1.0:
            raise ValueError("val_fraction must be in [0, 1)")
        if not 0.0 <= self.sda_corruption < 1.0:
            raise ValueError("sda_corruption must be in [0, 1)")
        self.thresholds = tuple((float(a), float(b)) for a, b in self.thresholds)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["thresholds"] = [list(t) for t in self.thresholds]
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> TrainConfig:
        d = dict(d)
        d["thresholds"] = tuple(tuple(t) for t in d.get("thresholds", ()))
        return cls(**d)
