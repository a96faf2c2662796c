"""Deep baselines without embedding, trained as binary classifiers (paper, "Baselines" 7, 8).

``deep_no_embedding`` / ``deep_no_embedding_noise`` use :class:`ConcatScorer`;
``deep_multimodal_no_embedding`` / ``deep_multimodal_no_embedding_noise`` (the ISRR 2015 model)
use :class:`MultimodalScorer`. Every (training task, demonstration) pair is labelled 1 (the
trajectory suits the task) or 0:

* without noise handling every crowd demonstration of a task is a positive for it and the
  demonstrations of the other training tasks are negatives (all crowd labels trusted);
* with noise handling (paper, "Label Noise") the positives of task i are T_i,S (any training
  demonstration within t_S DTW-MT of the task's consensus tau*_i) and the negatives T_i,D
  (further than t_D); (t_S, t_D) is chosen from ``THRESHOLDS`` on the held-out tasks.

Training: binary cross-entropy, AdaDelta (lr 1, rho 0.95), minibatches of 32 tasks with
``POS`` positives and ``NEG`` negatives each drawn per epoch, at most ``MAX_EPOCHS`` epochs with
early stopping on 10 % of the training tasks held out (by object): every ``EVAL_EVERY`` epochs
the held-out tasks are answered by scoring every library trajectory and the mean DTW-MT to
their consensus is the validation score; the best weights are kept (ties keep the later ones),
and ``PATIENCE`` evaluations without improvement stop the run, not before ``MIN_EPOCHS``.
Inference scores the test pair with every training trajectory and transfers the argmax.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from ml.baselines.deep_nets import ConcatScorer, MultimodalScorer, Scorer, score_all
from ml.baselines.library import consensus_of, demo_distances, demos_of, split_validation
from ml.features import trajectory_vectors_from_fixed

THRESHOLDS = ((5.0, 10.0), (7.5, 15.0))  # (t_S, t_D) in DTW-MT, the same grid as ours
MAX_EPOCHS = 60
EVAL_EVERY = 2
PATIENCE = 6
MIN_EPOCHS = 16
BATCH_TASKS = 32
POS, NEG = 4, 8


class DeepScoringModel:
    """A scoring network over (p, l, tau) trained as a binary classifier (see module doc)."""

    requires: frozenset[str] = frozenset()

    def __init__(
        self, *, multimodal: bool, noise_handling: bool, max_epochs: int = MAX_EPOCHS
    ) -> None:
        if max_epochs < 1:
            raise ValueError(f"max_epochs must be >= 1, got {max_epochs}")
        self.max_epochs = max_epochs
        self.multimodal = multimodal
        self.noise_handling = noise_handling
        base = "deep_multimodal_no_embedding" if multimodal else "deep_no_embedding"
        self.name = base + ("_noise" if noise_handling else "")
        self.net: Scorer | None = None
        self.thresholds: tuple[float, float] | None = None
        self.epochs_run = 0
        self._lib: np.ndarray | None = None
        self._mean = np.zeros(1, dtype=np.float32)
        self._scale = np.ones(1, dtype=np.float32)

    # ---- inputs ------------------------------------------------------------------------------
    def _tau(self, bundle: Any, demos: np.ndarray) -> torch.Tensor:
        x = trajectory_vectors_from_fixed(np.asarray(bundle.T)[demos])
        return torch.from_numpy((x - self._mean) * self._scale)

    @staticmethod
    def _task(bundle: Any, tasks: np.ndarray) -> tuple[torch.Tensor, torch.Tensor]:
        p = torch.from_numpy(np.asarray(bundle.P, dtype=np.float32)[tasks])
        lang = torch.from_numpy(np.asarray(bundle.L, dtype=np.float32)[tasks])
        return p, lang

    def _new_net(self, bundle: Any) -> Scorer:
        n_p, n_l = np.asarray(bundle.P).shape[1], np.asarray(bundle.L).shape[1]
        n_tau = int(np.asarray(bundle.T).shape[1]) * 10
        cls = MultimodalScorer if self.multimodal else ConcatScorer
        return cls(n_p, n_l, n_tau)

    # ---- labels ------------------------------------------------------------------------------
    def _labels(
        self,
        bundle: Any,
        fit_tasks: np.ndarray,
        lib: np.ndarray,
        dist: np.ndarray,
        thresholds: tuple[float, float] | None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(tasks kept, positives (nf, K) bool, negatives (nf, K) bool) over library ``lib``."""
        lib_task = np.asarray(bundle.demo_task)[lib]
        own = lib_task[None, :] == fit_tasks[:, None]
        if thresholds is None:
            pos, neg = own, ~own
        else:
            star = consensus_of(bundle, fit_tasks, dist)
            d = dist[np.ix_(star, lib)]
            pos, neg = d < thresholds[0], d > thresholds[1]
        keep = pos.any(axis=1) & neg.any(axis=1)
        return fit_tasks[keep], pos[keep], neg[keep]

    # ---- training ----------------------------------------------------------------------------
    def _train(
        self,
        bundle: Any,
        fit_tasks: np.ndarray,
        val_tasks: np.ndarray,
        lib: np.ndarray,
        dist: np.ndarray,
        thresholds: tuple[float, float] | None,
        seed: int,
    ) -> tuple[Scorer, float, int]:
        torch.manual_seed(seed)
        rng = np.random.default_rng(seed)
        tasks, pos, neg = self._labels(bundle, fit_tasks, lib, dist, thresholds)
        if len(tasks) == 0:
            raise ValueError(f"{self.name}: no training task has both positives and negatives")
        net = self._new_net(bundle)
        opt = torch.optim.Adadelta(net.parameters(), lr=1.0, rho=0.95, eps=1e-6)
        loss_fn = torch.nn.BCEWithLogitsLoss()
        tau_lib = self._tau(bundle, lib)
        p_all, l_all = self._task(bundle, tasks)
        val_truth = consensus_of(bundle, val_tasks, dist) if len(val_tasks) else None
        p_val, l_val = self._task(bundle, val_tasks)
        best = (np.inf, {k: v.clone() for k, v in net.state_dict().items()}, 0)
        stale = 0
        epoch = 0
        for epoch in range(1, self.max_epochs + 1):
            net.train()
            order = rng.permutation(len(tasks))
            for start in range(0, len(tasks), BATCH_TASKS):
                idx = order[start : start + BATCH_TASKS]
                rows, cols, ys = [], [], []
                for b, i in enumerate(idx):
                    for mask, y, n in ((pos[i], 1.0, POS), (neg[i], 0.0, NEG)):
                        choice = rng.choice(np.flatnonzero(mask), size=n)
                        rows.extend([b] * n)
                        cols.extend(choice.tolist())
                        ys.extend([y] * n)
                r, c = torch.tensor(rows), torch.tensor(cols)
                sel = torch.from_numpy(idx)
                # query half once per task of the batch, trajectory half per triple (exact)
                q = net.query(p_all[sel], l_all[sel])
                logits = net.head(q[r] + net.library(tau_lib[c]))
                loss = loss_fn(logits, torch.tensor(ys))
                opt.zero_grad()
                loss.backward()
                opt.step()
            if val_truth is None or epoch % EVAL_EVERY:
                continue
            net.eval()
            with torch.no_grad():
                pred = lib[score_all(net, p_val, l_val, tau_lib).argmax(dim=1).numpy()]
            score = float(np.mean(dist[pred, val_truth]))
            if score <= best[0]:  # ties go to the longer-trained weights
                best = (score, {k: v.clone() for k, v in net.state_dict().items()}, epoch)
                stale = 0
            else:
                stale += 1
                if stale >= PATIENCE and epoch >= min(MIN_EPOCHS, self.max_epochs):
                    break
        if val_truth is None:
            return net, np.nan, epoch
        net.load_state_dict(best[1])
        return net, best[0], best[2]

    def fit(self, bundle: Any, train_tasks: np.ndarray, *, seed: int) -> None:
        dist = demo_distances(bundle)
        fit_tasks, val_tasks = split_validation(bundle, train_tasks, seed=seed)
        lib = demos_of(bundle, fit_tasks)
        x = trajectory_vectors_from_fixed(np.asarray(bundle.T)[lib])
        self._mean = x.mean(axis=0)
        self._scale = (1.0 / np.maximum(x.std(axis=0), 1e-3)).astype(np.float32)
        grid = THRESHOLDS if self.noise_handling else (None,)
        results = [
            (self._train(bundle, fit_tasks, val_tasks, lib, dist, th, seed), th) for th in grid
        ]
        (net, _, epochs), th = min(
            results, key=lambda r: r[0][1] if np.isfinite(r[0][1]) else np.inf
        )
        self.net, self.thresholds, self.epochs_run = net, th, epochs
        self._lib = demos_of(bundle, train_tasks)

    def scores(self, bundle: Any, test_tasks: np.ndarray) -> torch.Tensor:
        """(n_test, K) scores of every test pair with every library trajectory."""
        if self.net is None or self._lib is None:
            raise ValueError(f"{self.name}: predict before fit")
        self.net.eval()
        p, lang = self._task(bundle, np.asarray(test_tasks, dtype=np.int64))
        with torch.no_grad():
            return score_all(self.net, p, lang, self._tau(bundle, self._lib))

    def predict(self, bundle: Any, test_tasks: np.ndarray) -> np.ndarray:
        assert self._lib is not None or self.net is None
        s = self.scores(bundle, test_tasks)
        assert self._lib is not None
        return self._lib[s.argmax(dim=1).numpy()].astype(np.int64)
