"""Train the deep multimodal embedding (paper, "Learning Joint Point-cloud/Language/Trajectory
Model") and the Table 1 variants built from it.

    robobarista train --dataset DIR --out ckpt/           # or --features F.npz
    python -c "from ml.train import VARIANTS; m = VARIANTS['ours'](); ..."

A fit runs, in order (``TrainConfig.pretrain``):

1. sparse de-noising auto-encoders for the first layers (``ml/training/sda.py``);
2. h2,pl pre-training with the most violating language and h2,tau pre-training with the
   duplicated weight-shared layer (``ml/training/embedding.py``), on T_S / T_D of
   ``ml/training/data.py``;
3. fine-tuning of h3 (all layers) with the loss-augmented hinge, AdaDelta, minibatches, early
   stopping on 10 % of the training tasks held out (mean DTW-MT of the top-1 trajectory).

Steps 2-3 run once per candidate (t_S, t_D) pair of ``TrainConfig.thresholds``; the pair with
the best held-out score is kept. Everything is seeded (numpy and torch) so the same bundle,
tasks and seed give the same network; CUDA is used when present (``device="auto"``).

Choices where the paper is silent (each a TrainConfig field):

- Delta in the margins is DTW-MT x ``delta_scale`` (0.1), so a margin unit is 10 DTW-MT and the
  LMNN-like baseline's constant margin of 1 is on the same scale; alpha = 1 in the search.
- An epoch draws ``items_per_task`` (4) of each task's (task, similar demo) pairs; the data
  augmentation of T_S makes the full product too large for the CPU budget.
- Held-out score: mean DTW-MT of the top-1 trajectory to the held-out task's consensus tau*
  (crowd-only, like the training data); without noise handling, to all of its demos.
- With noise handling the library that predictions come from holds only *trusted* demos
  (within t_S of their own task's tau*): a demo the consensus rejects is never transferred.
- Pre-training compares the embedding layers before their ReLU (ml/training/embedding.py).
- The h2,pl pre-training keeps its epoch with the best held-out score (each held-out point
  cloud picks the most similar training language; DTW-MT of that task's tau*), not the last.
- Before fine-tuning, every pre-trained layer is scaled back to the Frobenius norm its weights
  had at initialisation (weights and bias by the same factor, so each unit keeps its
  hyperplane): ``TrainConfig.pretrain_rescale``. Pre-training grows the weights (the SDA
  layer on the point cloud from norm 8 to 29) and from that scale the h3 hinge is satisfied
  on the training tasks within a few epochs and overfits; the rescaled network keeps what
  pre-training learned (the directions) and fine-tunes like a fresh one (docs/models.md).
"""

from __future__ import annotations

import copy
import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np
import torch

from ml.bundle import Bundle
from ml.features import trajectory_vectors_from_fixed
from ml.model import EmbeddingConfig, EmbeddingNet
from ml.training import data as fitdata
from ml.training import embedding, sda
from ml.training.config import TrainConfig
from ml.training.loop import progress_bar


def resolve_device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise ValueError("device 'cuda' asked for but CUDA is not available")
    return torch.device(name)


def _tensors(
    bundle: Bundle, data: fitdata.FitData, tau: np.ndarray, cfg: TrainConfig, device: torch.device
) -> embedding.Tensors:
    def f(a: np.ndarray) -> torch.Tensor:
        return torch.as_tensor(np.ascontiguousarray(a), dtype=torch.float32, device=device)

    return embedding.Tensors(
        p=f(bundle.P[data.fit_tasks]),
        lang=f(bundle.L[data.fit_tasks]),
        tau=f(tau[data.lib]),
        D_lib=f(data.D_lib * cfg.delta_scale),
        p_val=f(bundle.P[data.val_tasks]),
        l_val=f(bundle.L[data.val_tasks]),
        D_val=f(data.D_val),
        star=torch.as_tensor(data.star, device=device),
    )


def init_net(
    bundle: Bundle, train_tasks: np.ndarray, lib: np.ndarray, tau: np.ndarray, cfg: TrainConfig
) -> EmbeddingNet:
    """A fresh network sized for ``bundle``, with input masks and trajectory statistics."""
    net = EmbeddingNet(
        EmbeddingConfig(n_p=bundle.P.shape[1], n_l=bundle.L.shape[1], n_tau=tau.shape[1], **cfg.net)
    )
    seen_p = (bundle.P[train_tasks] != 0).any(axis=0)
    seen_l = (bundle.L[train_tasks] != 0).any(axis=0)
    if not seen_l.any():
        raise ValueError("the training instructions use no vocabulary word (empty vocabulary)")
    mean = tau[lib].mean(axis=0)
    std = tau[lib].std(axis=0)
    with torch.no_grad():
        net.pl.in_mask_p.copy_(torch.as_tensor(seen_p, dtype=torch.float32))
        net.pl.in_mask_l.copy_(torch.as_tensor(seen_l, dtype=torch.float32))
        net.traj.in_mean.copy_(torch.as_tensor(mean, dtype=torch.float32))
        net.traj.in_scale.copy_(
            torch.as_tensor(
                np.where(std > 1e-6, 1.0 / np.maximum(std, 1e-6), 0.0), dtype=torch.float32
            )
        )
    return net


def weight_norms(net: torch.nn.Module) -> dict[str, float]:
    """Frobenius norm of the weight of every linear layer of ``net``, by module name."""
    return {
        name: float(m.weight.detach().norm())
        for name, m in net.named_modules()
        if isinstance(m, torch.nn.Linear)
    }


def restore_scale(net: torch.nn.Module, norms: dict[str, float]) -> None:
    """Scale each linear layer (weight and bias alike) so its weight norm is ``norms[name]``.

    Directions and each unit's hyperplane are kept; only the layer's gain changes. Layers that
    pre-training did not touch already have their initial norm (factor 1)."""
    with torch.no_grad():
        for name, m in net.named_modules():
            if isinstance(m, torch.nn.Linear) and name in norms:
                factor = norms[name] / max(float(m.weight.norm()), 1e-12)
                m.weight.mul_(factor)
                if m.bias is not None:
                    m.bias.mul_(factor)


class EmbeddingModel:
    """Our model (and its Table 1 ablations) behind the evaluation's Model protocol."""

    def __init__(self, config: TrainConfig | None = None, name: str = "ours") -> None:
        self.config = config or TrainConfig()
        self.name = name
        self.requires: frozenset[str] = (
            frozenset({"expert_demos"}) if self.config.train_sources == "expert" else frozenset()
        )
        self.net: EmbeddingNet | None = None
        self.library: np.ndarray = np.zeros(0, dtype=np.int64)  # bundle demo indices
        self.library_emb: np.ndarray = np.zeros((0, 0), dtype=np.float32)  # (K, M)
        self.thresholds: tuple[float, float] | None = None
        self.history: dict[str, Any] = {}
        self.val_score: float | None = None
        self.counts: dict[str, int] = {}

    def unsupported(self, bundle: Bundle) -> str | None:
        if self.config.train_sources == "expert" and not bundle.has("experts"):
            return "bundle has no expert demonstrations (demo_source == 1)"
        return None

    # ---- training ----------------------------------------------------------------------------
    def fit(self, bundle: Bundle, train_tasks: np.ndarray, *, seed: int = 0) -> None:
        """Train on ``train_tasks`` (bundle task indices); deterministic for a given seed."""
        previous = torch.get_num_threads()
        if self.config.threads > 0:
            torch.set_num_threads(self.config.threads)
        # AdaDelta's running averages of tiny squared gradients become subnormal floats, which
        # make every CPU step (sqrt, add) 100x slower; flushing them to zero changes nothing else
        torch.set_flush_denormal(True)
        try:
            self._fit(bundle, train_tasks, seed)
        finally:
            torch.set_flush_denormal(False)
            torch.set_num_threads(previous)

    def _fit(self, bundle: Bundle, train_tasks: np.ndarray, seed: int) -> None:
        cfg = self.config
        t0 = time.perf_counter()
        rng = np.random.default_rng(seed)
        torch.manual_seed(seed)
        device = resolve_device(cfg.device)
        data = fitdata.prepare(bundle, train_tasks, cfg, rng)
        tau = trajectory_vectors_from_fixed(bundle.T)
        net = init_net(bundle, np.asarray(train_tasks), data.lib, tau, cfg).to(device)
        init_norms = weight_norms(net)
        t = _tensors(bundle, data, tau, cfg, device)
        validate = len(data.val_tasks) > 0
        history: dict[str, Any] = {}
        with progress_bar(cfg.quiet) as bar:
            if cfg.pretrain in ("ours", "sda"):
                gen = torch.Generator(device="cpu").manual_seed(seed)
                history["sda"] = sda.pretrain(
                    net, t.p, t.lang, t.tau, cfg, rng, gen, bar, stacked=cfg.pretrain == "sda"
                )
            base = copy.deepcopy(net.state_dict())
            pairs = cfg.thresholds if (cfg.noise_handling and validate) else cfg.thresholds[:1]
            best: tuple[float, int, dict[str, Any], dict[str, Any]] | None = None
            for c, (t_s, t_d) in enumerate(pairs):
                net.load_state_dict(base)
                crng = np.random.default_rng([seed, c])
                torch.manual_seed(seed * 1000 + c)
                sets = fitdata.make_sets(data, cfg, t_s, t_d)
                run: dict[str, Any] = {"t_s": t_s, "t_d": t_d, "items": len(sets.item_task)}
                if cfg.pretrain == "ours":
                    run["h2_pl"] = embedding.pretrain_pl(
                        net, t, sets, cfg, crng, bar, validate=validate
                    )
                    run["h2_tau"] = embedding.pretrain_tau(net, t, sets, cfg, crng, bar)
                if cfg.pretrain != "none" and cfg.pretrain_rescale:
                    restore_scale(net, init_norms)
                run["h3"] = embedding.finetune(net, t, sets, cfg, crng, bar, validate=validate)
                keep = embedding.library_mask(sets, cfg, device)
                score = embedding.validation_score(net, t, keep) if validate else float("nan")
                run["val_dtw_mt"] = score
                history[f"thresholds_{c}"] = run
                if best is None or (validate and score < best[0]):
                    best = (score, c, copy.deepcopy(net.state_dict()), run)
        assert best is not None
        net.load_state_dict(best[2])
        net.eval()
        self.net = net
        self.thresholds = (best[3]["t_s"], best[3]["t_d"])
        self.val_score = None if not validate else float(best[0])
        self.history = history
        self.library = data.lib_all.copy()
        if cfg.library == "trusted" and cfg.noise_handling:
            self.library = self.library[data.lib_all_star_dist < self.thresholds[0]]
        self.library_emb = self.embed_demos(bundle, self.library)
        self.counts = {
            "train_tasks": int(len(np.unique(train_tasks))),
            "fit_tasks": int(len(data.fit_tasks)),
            "val_tasks": int(len(data.val_tasks)),
            "train_demos": int(len(data.lib)),
            "library": int(len(self.library)),
            "seconds": int(round(time.perf_counter() - t0)),
        }

    # ---- inference ---------------------------------------------------------------------------
    def _require(self) -> EmbeddingNet:
        if self.net is None:
            raise ValueError(f"model {self.name!r} is not fitted")
        return self.net

    def _device(self) -> torch.device:
        return next(self._require().parameters()).device

    def embed_tasks(self, bundle: Bundle, tasks: np.ndarray, *, layer: str = "h3") -> np.ndarray:
        """(len(tasks), M) h3 embeddings of tasks, or ``layer="h2pl"`` for (.., N_2,pl)."""
        net, dev = self._require(), self._device()
        tasks = np.asarray(tasks, dtype=np.int64)
        p = torch.as_tensor(bundle.P[tasks], dtype=torch.float32, device=dev)
        lang = torch.as_tensor(bundle.L[tasks], dtype=torch.float32, device=dev)
        with torch.no_grad():
            out = net.pl.h2(p, lang) if layer == "h2pl" else net.embed_pl(p, lang)
        return out.cpu().numpy()

    def embed_demos(self, bundle: Bundle, demos: np.ndarray, *, layer: str = "h3") -> np.ndarray:
        """(len(demos), M) h3 embeddings of bundle demos (``layer="h2tau"`` for h2,tau)."""
        net, dev = self._require(), self._device()
        tau = trajectory_vectors_from_fixed(bundle.T[np.asarray(demos, dtype=np.int64)])
        x = torch.as_tensor(tau, dtype=torch.float32, device=dev)
        with torch.no_grad():
            out = net.traj.h2(x) if layer == "h2tau" else net.embed_traj(x)
        return out.cpu().numpy()

    def predict(self, bundle: Bundle, test_tasks: np.ndarray) -> np.ndarray:
        """Bundle demo index of the most similar library trajectory for each test task."""
        x = self.embed_tasks(bundle, test_tasks)
        if len(x) == 0:
            return np.zeros(0, dtype=np.int64)
        return self.library[np.argmax(x @ self.library_emb.T, axis=1)].astype(np.int64)


def train_to_checkpoint(
    bundle: Bundle,
    out_dir: Any,
    *,
    variant_name: str = "ours",
    seed: int = 0,
    quiet: bool = False,
    device: str = "auto",
    overrides: dict[str, Any] | None = None,
) -> tuple[EmbeddingModel, Any]:
    """Fit ``variant_name`` on every task of ``bundle`` and write a checkpoint directory.

    Only the demos the variant learns from are kept (so DTW-MT is computed for them alone);
    10 % of the tasks are still held out inside the fit for early stopping. ``overrides``
    replaces TrainConfig fields (ValueError on an unknown field or a bad value).
    """
    from ml.checkpoint import save_checkpoint

    if variant_name not in VARIANTS:
        raise ValueError(f"unknown variant {variant_name!r}; known: {', '.join(VARIANTS)}")
    model = VARIANTS[variant_name]()
    unknown = set(overrides or {}) - set(TrainConfig.__dataclass_fields__)
    if unknown:
        raise ValueError(f"unknown TrainConfig field(s) {', '.join(sorted(unknown))}")
    model.config = replace(model.config, quiet=quiet, device=device, **(overrides or {}))
    reason = model.unsupported(bundle)
    if reason:
        raise ValueError(f"{variant_name}: {reason}")
    sub = bundle.select_demos(fitdata.source_mask(bundle, model.config.train_sources))
    tasks = np.unique(sub.demo_task)
    model.fit(sub, tasks, seed=seed)
    return model, save_checkpoint(model, sub, out_dir, extra_meta={"seed": seed})


def variant(name: str, **changes: Any) -> Callable[[], EmbeddingModel]:
    def make() -> EmbeddingModel:
        return EmbeddingModel(replace(TrainConfig(quiet=True), **changes), name=name)

    make.__name__ = f"make_{name}"
    return make


#: Table 1 rows built from our model (paper, "Baselines", 9-14).
VARIANTS: dict[str, Callable[[], EmbeddingModel]] = {
    "ours": variant("ours"),
    "ours_no_pretraining": variant("ours_no_pretraining", pretrain="none"),
    "ours_sda": variant("ours_sda", pretrain="sda"),
    "ours_no_noise_handling": variant("ours_no_noise_handling", noise_handling=False),
    "ours_experts": variant("ours_experts", train_sources="expert"),
    "lmnn": variant("lmnn", loss_augmented=False),
}
