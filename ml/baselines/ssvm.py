"""Baselines 3 and 4: the structured SVM and the latent SSVM with kinematic structure.

Paper, "Baselines": a discriminant F(p, l, tau) = w . phi(p, l, tau) is learned; at test time the
training trajectory that maximises F for the test (p, l) is transferred. Training is the 1-slack
cutting-plane method (:mod:`ml.baselines.cutting_plane`) with DTW-MT as the loss Delta (scaled
by 0.1 so that one margin unit is 10 DTW-MT, the accuracy threshold), and loss-augmented
inference ``argmax_tau Delta(y_i, tau) + w . phi(p_i, l_i, tau)``. Joint features are in
:mod:`ml.baselines.ssvm_features`.

``ssvm``: phi = [phi(tau); phi(p, tau); phi(l) (x) phi(tau)].

``lssvm_kinematic`` (Yu and Joachims 2009 latent SSVM, kinematic z after Sturm et al. 2011):
phi adds phi(l, z) = phi(l) (x) type(z) and phi(p, tau, z); z = (joint type, centre, axis) is
latent. CCCP: impute z_i = argmax_z w . phi(p_i, l_i, y_i, z) for the labels, then solve the
SSVM with inference over (tau, z) jointly; ``OUTER`` rounds. At test time (tau, z) are maximised
jointly and tau is transferred.

Label of a training task: its crowd consensus tau* (the least mean DTW-MT to the task's other
crowd demonstrations). Bounded training: the loss-augmented search of a training task runs over
its label plus ``N_CANDIDATES`` library trajectories drawn once (seeded), ``MAX_ITER`` cutting
planes per solve; C is chosen from ``C_GRID`` on 10 % of the training tasks held out (mean
DTW-MT of the transfers). Test-time inference is exact over the whole library.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ml.baselines import cutting_plane
from ml.baselines import ssvm_features as sf
from ml.baselines.library import consensus_of, demo_distances, demos_of, split_validation

DELTA_SCALE = 0.1
N_CANDIDATES = 100
MAX_ITER = 40
OUTER = 3
C_GRID = (1.0, 10.0, 100.0)
N_ISOMAP_FIT = 500


@dataclass
class _Examples:
    """Precomputed joint-feature pieces of ``n`` tasks x ``c`` candidate trajectories."""

    tasks: np.ndarray  # (n,) bundle task
    cand: np.ndarray  # (n, c) local library index
    lang: np.ndarray  # (n, Nl)
    ptau: np.ndarray  # (n, c, D_PTAU)
    kin: np.ndarray | None  # (n, c, Z, N_KIN)
    delta: np.ndarray | None  # (n, c) scaled loss to the label (training only)
    label: np.ndarray | None  # (n,) position of the label in cand (training only)


class StructuredSVMModel:
    """SSVM (``latent=False``) or latent SSVM with kinematic structure (``latent=True``)."""

    requires: frozenset[str] = frozenset()

    def __init__(self, *, latent: bool) -> None:
        self.latent = latent
        self.name = "lssvm_kinematic" if latent else "ssvm"
        self.C = C_GRID[0]
        self.w: np.ndarray | None = None
        self.constraints = 0
        self._lib: np.ndarray | None = None
        self._phi_t: np.ndarray | None = None
        self._traj = sf.TrajectoryEmbedding()
        self._ptau = sf.PartTrajectoryEmbedding()
        self._pcells: list[np.ndarray] = []
        self._tcells: list[np.ndarray] = []
        self._z: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    # ---- feature layout ----------------------------------------------------------------------
    def _dims(self, n_l: int) -> list[int]:
        dims = [self._phi_t.shape[1], sf.D_PTAU, n_l * self._phi_t.shape[1]]  # type: ignore[union-attr]
        if self.latent:
            dims += [n_l * len(sf.JOINT_TYPES), sf.N_KIN]
        return dims

    def _split(self, w: np.ndarray, n_l: int) -> list[np.ndarray]:
        out, start = [], 0
        for d in self._dims(n_l):
            out.append(w[start : start + d])
            start += d
        return out

    def _examples(
        self,
        bundle: Any,
        tasks: np.ndarray,
        cand: np.ndarray,
        labels: np.ndarray | None,
        dist: np.ndarray | None,
    ) -> _Examples:
        assert self._lib is not None
        n, c = cand.shape
        pairs = np.stack([np.repeat(tasks, c), self._lib[cand.ravel()]], axis=1)
        cube = sf.cubes(self._pcells, self._tcells, pairs)
        ptau = self._ptau.transform(cube).reshape(n, c, -1)
        ptau = np.pad(ptau, ((0, 0), (0, 0), (0, sf.D_PTAU - ptau.shape[2])))
        kin = None
        if self.latent:
            assert self._z is not None
            types, axes, centres = self._z
            kin = sf.kinematic_features(
                np.asarray(bundle.T), self._pcells, pairs[:, 0], pairs[:, 1], types, axes, centres
            ).reshape(n, c, len(types), sf.N_KIN)
        delta = label = None
        if labels is not None and dist is not None:
            delta = DELTA_SCALE * dist[labels[:, None], self._lib[cand]]
            label = np.argmax(self._lib[cand] == labels[:, None], axis=1)
        return _Examples(
            tasks=tasks,
            cand=cand,
            lang=np.asarray(bundle.L, dtype=np.float64)[tasks],
            ptau=ptau,
            kin=kin,
            delta=delta,
            label=label,
        )

    def _scores(self, w: np.ndarray, ex: _Examples) -> np.ndarray:
        """w . phi for every (task, candidate[, z]): (n, c) or (n, c, Z)."""
        assert self._phi_t is not None
        blocks = self._split(w, ex.lang.shape[1])
        phi_t = self._phi_t[ex.cand]  # (n, c, D_TAU)
        W_l = blocks[2].reshape(ex.lang.shape[1], -1)
        s = phi_t @ blocks[0] + ex.ptau @ blocks[1] + np.einsum("ncd,nd->nc", phi_t, ex.lang @ W_l)
        if not self.latent:
            return s
        assert ex.kin is not None and self._z is not None
        types = self._z[0]
        W_lz = blocks[3].reshape(ex.lang.shape[1], len(sf.JOINT_TYPES))
        sz = (ex.lang @ W_lz)[:, types]  # (n, Z)
        return s[:, :, None] + sz[:, None, :] + ex.kin @ blocks[4]

    def _psi_mean(self, ex: _Examples, pos: np.ndarray, z: np.ndarray | None) -> np.ndarray:
        """Mean joint feature over tasks of candidate ``pos[i]`` (and latent ``z[i]``)."""
        assert self._phi_t is not None
        rows = np.arange(len(pos))
        phi_t = self._phi_t[ex.cand[rows, pos]]  # (n, D_TAU)
        parts = [
            phi_t.mean(0),
            ex.ptau[rows, pos].mean(0),
            (ex.lang.T @ phi_t / len(pos)).ravel(),
        ]
        if self.latent:
            assert z is not None and ex.kin is not None and self._z is not None
            onehot = np.eye(len(sf.JOINT_TYPES))[self._z[0][z]]
            parts += [(ex.lang.T @ onehot / len(pos)).ravel(), ex.kin[rows, pos, z].mean(0)]
        return np.concatenate(parts)

    # ---- training ----------------------------------------------------------------------------
    def _solve(self, ex: _Examples, C: float) -> np.ndarray:
        assert ex.delta is not None and ex.label is not None
        dim = int(sum(self._dims(ex.lang.shape[1])))
        rows = np.arange(len(ex.tasks))
        w = np.zeros(dim)
        rounds = OUTER if self.latent else 1
        delta = ex.delta
        assert delta is not None  # training examples always carry their losses
        for _ in range(rounds):
            z_lab = None
            if self.latent:
                z_lab = np.argmax(self._scores(w, ex)[rows, ex.label], axis=1)
            psi_lab = self._psi_mean(ex, ex.label, z_lab)

            def oracle(wc: np.ndarray, psi_lab: np.ndarray = psi_lab) -> tuple[np.ndarray, float]:
                s = self._scores(wc, ex)
                if self.latent:
                    aug = s + delta[:, :, None]
                    flat = aug.reshape(len(rows), -1).argmax(axis=1)
                    pos, z = np.unravel_index(flat, aug.shape[1:])
                else:
                    pos, z = np.argmax(s + delta, axis=1), None
                g = psi_lab - self._psi_mean(ex, pos, z)
                return g, float(delta[rows, pos].mean())

            w, n_con = cutting_plane.train(oracle, dim, C=C, max_iter=MAX_ITER, w0=w)
            self.constraints = n_con
        return w

    def _prepare(self, bundle: Any, tasks: np.ndarray, seed: int) -> None:
        """Library, phi(tau) and the phi(p, tau) Isomap for a fit on ``tasks``."""
        rng = np.random.default_rng(seed)
        P, _, T = sf.bundle_arrays(bundle)
        self._lib = demos_of(bundle, tasks)
        self._traj.fit(T[self._lib])
        phi = self._traj.transform(T[self._lib])
        self._phi_t = np.pad(phi, ((0, 0), (0, sf.D_TAU - phi.shape[1])))
        self._pcells = sf.part_cells(P)
        self._tcells = sf.trajectory_cells(T)
        demo_task = np.asarray(bundle.demo_task)
        own = self._lib[rng.permutation(len(self._lib))[: N_ISOMAP_FIT // 2]]
        other = rng.choice(self._lib, size=len(own))
        rand_tasks = rng.choice(tasks, size=len(own))
        pairs = np.concatenate(
            [np.stack([demo_task[own], own], 1), np.stack([rand_tasks, other], 1)]
        )
        self._ptau.fit(sf.cubes(self._pcells, self._tcells, pairs))
        if self.latent:
            self._z = sf.latent_candidates(P)

    def _train_examples(self, bundle: Any, tasks: np.ndarray, dist: np.ndarray, seed: int) -> Any:
        assert self._lib is not None
        rng = np.random.default_rng(seed + 1)
        labels = consensus_of(bundle, tasks, dist)
        pos_of = {int(d): k for k, d in enumerate(self._lib)}
        n_c = min(N_CANDIDATES, len(self._lib) - 1)
        cand = np.empty((len(tasks), n_c + 1), dtype=np.int64)
        for i, y in enumerate(labels):
            others = np.setdiff1d(np.arange(len(self._lib)), [pos_of[int(y)]])
            cand[i, 0] = pos_of[int(y)]
            cand[i, 1:] = rng.choice(others, size=n_c, replace=False)
        return self._examples(bundle, tasks, cand, labels, dist)

    def _infer(self, bundle: Any, tasks: np.ndarray, w: np.ndarray) -> np.ndarray:
        assert self._lib is not None
        out = np.empty(len(tasks), dtype=np.int64)
        full = np.arange(len(self._lib))
        for start in range(0, len(tasks), 8):
            chunk = tasks[start : start + 8]
            ex = self._examples(bundle, chunk, np.tile(full, (len(chunk), 1)), None, None)
            s = self._scores(w, ex)
            if self.latent:
                s = s.max(axis=2)
            out[start : start + len(chunk)] = self._lib[np.argmax(s, axis=1)]
        return out

    def fit(self, bundle: Any, train_tasks: np.ndarray, *, seed: int) -> None:
        dist = demo_distances(bundle)
        train_tasks = np.unique(np.asarray(bundle.demo_task)[demos_of(bundle, train_tasks)])
        fit_tasks, val_tasks = split_validation(bundle, train_tasks, seed=seed)
        if len(val_tasks) and len(C_GRID) > 1:
            self._prepare(bundle, fit_tasks, seed)
            ex = self._train_examples(bundle, fit_tasks, dist, seed)
            truth = consensus_of(bundle, val_tasks, dist)
            scores = []
            for C in C_GRID:
                w = self._solve(ex, C)
                scores.append(float(np.mean(dist[self._infer(bundle, val_tasks, w), truth])))
            self.C = C_GRID[int(np.argmin(scores))]
        self._prepare(bundle, train_tasks, seed)
        self.w = self._solve(self._train_examples(bundle, train_tasks, dist, seed), self.C)

    def predict(self, bundle: Any, test_tasks: np.ndarray) -> np.ndarray:
        if self.w is None:
            raise ValueError(f"{self.name}: predict before fit")
        return self._infer(bundle, np.asarray(test_tasks, dtype=np.int64), self.w)
