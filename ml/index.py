"""Nearest-trajectory search in the joint embedding (paper, "Inference").

Every library trajectory is embedded into h3 once (``library (K, M)``). A query embeds one
(point cloud, instruction) pair with Phi_P,L and returns the library row with the largest dot
product, exactly:

    argmax_k  Phi_P,L(p, l) . library[k]

Three paths, all exact and equal:

- :meth:`EmbeddingIndex.query_sparse` (the lean single query): the occupancy grid and bag of
  words are sparse, so the first layers only add the weight columns of the occupied voxels and
  present words; every later layer, and the library scores, are row updates that skip the
  inputs a ReLU zeroed. The whole query is one compiled numba call on float32 weights laid
  out (transposed, contiguous) at build time.
- :meth:`EmbeddingIndex.query_batch`: dense (B, Np), (B, Nl) inputs, BLAS matrix products.
- faiss (optional extra ``faiss``, imported lazily): an exact inner-product index
  (``IndexFlatIP``) for libraries past ``FAISS_MIN`` trajectories, when faiss is installed.

The weights come from an ``ml.model.EmbeddingNet`` (the input masks are folded into the first
layers, the trajectory tower is not needed at query time).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit

FAISS_MIN = 100_000


@njit(cache=True, fastmath=True, nogil=True)
def _axpy(y, a, x):
    """y += a * x over contiguous float32 rows (vectorised by the compiler)."""
    for i in range(y.shape[0]):
        y[i] += a * x[i]


@njit(cache=True, fastmath=True, nogil=True)
def _query(w1p, b1p, p_idx, p_val, w1l, b1l, l_idx, l_val, w2pt, w2lt, b2p, w3t, b3, lib_t):
    """One query, every layer as row-axpy updates that skip the zero (ReLU'd) inputs."""
    h1p = b1p.copy()
    for a in range(p_idx.shape[0]):
        _axpy(h1p, p_val[a], w1p[p_idx[a]])
    h1l = b1l.copy()
    for a in range(l_idx.shape[0]):
        _axpy(h1l, l_val[a], w1l[l_idx[a]])
    h2 = b2p.copy()
    for i in range(h1p.shape[0]):
        if h1p[i] > 0.0:
            _axpy(h2, h1p[i], w2pt[i])
    for i in range(h1l.shape[0]):
        if h1l[i] > 0.0:
            _axpy(h2, h1l[i], w2lt[i])
    h3 = b3.copy()
    for i in range(h2.shape[0]):
        if h2[i] > 0.0:
            _axpy(h3, h2[i], w3t[i])
    scores = np.zeros(lib_t.shape[1], dtype=np.float32)
    for i in range(h3.shape[0]):
        if h3[i] > 0.0:
            _axpy(scores, h3[i], lib_t[i])
    best = 0
    best_s = scores[0]
    for k in range(1, scores.shape[0]):
        if scores[k] > best_s:
            best, best_s = k, scores[k]
    return best, best_s


def _relu(x: np.ndarray) -> np.ndarray:
    return np.maximum(x, 0.0, out=x)


@dataclass
class EmbeddingIndex:
    """Phi_P,L weights (float32, masks folded in) and the pre-embedded library."""

    w1p: np.ndarray  # (Np, N1p): transposed first layer, a row per input cell
    b1p: np.ndarray  # (N1p,)
    w1l: np.ndarray  # (Nl, N1l)
    b1l: np.ndarray  # (N1l,)
    w2p: np.ndarray  # (N2, N1p)
    b2p: np.ndarray  # (N2,)
    w2l: np.ndarray  # (N2, N1l)
    w3: np.ndarray  # (M, N2)
    b3: np.ndarray  # (M,)
    library: np.ndarray  # (K, M) float32 embedded trajectories
    _faiss: Any = None

    def __post_init__(self) -> None:
        for name in ("w1p", "b1p", "w1l", "b1l", "w2p", "b2p", "w2l", "w3", "b3", "library"):
            setattr(self, name, np.ascontiguousarray(getattr(self, name), dtype=np.float32))
        # transposed copies for the single-query kernel: one contiguous row per input unit
        self._w2pt = np.ascontiguousarray(self.w2p.T)
        self._w2lt = np.ascontiguousarray(self.w2l.T)
        self._w3t = np.ascontiguousarray(self.w3.T)
        self._lib_t = np.ascontiguousarray(self.library.T)
        self._ones = np.ones(max(self.n_p, self.n_l), dtype=np.float32)
        if len(self.library) == 0:
            raise ValueError("the library has no trajectory")
        if self.library.shape[1] != self.w3.shape[0]:
            raise ValueError("library embeddings and the network's h3 size differ")

    @classmethod
    def from_net(cls, net: Any, library: np.ndarray) -> EmbeddingIndex:
        """Build from an ``EmbeddingNet`` (any device) and its embedded library (K, M)."""
        sd = {k: v.detach().cpu().numpy() for k, v in net.pl.state_dict().items()}
        return cls(
            w1p=(sd["l1_p.weight"] * sd["in_mask_p"][None, :]).T,
            b1p=sd["l1_p.bias"],
            w1l=(sd["l1_l.weight"] * sd["in_mask_l"][None, :]).T,
            b1l=sd["l1_l.bias"],
            w2p=sd["l2_p.weight"],
            b2p=sd["l2_p.bias"],
            w2l=sd["l2_l.weight"],
            w3=sd["l3.weight"],
            b3=sd["l3.bias"],
            library=library,
        )

    @property
    def n_p(self) -> int:
        return int(self.w1p.shape[0])

    @property
    def n_l(self) -> int:
        return int(self.w1l.shape[0])

    def __len__(self) -> int:
        return int(self.library.shape[0])

    # ---- embedding ---------------------------------------------------------------------------
    def embed_batch(self, P: np.ndarray, L: np.ndarray) -> np.ndarray:
        """Dense (B, Np), (B, Nl) -> h3 (B, M) float32."""
        P = np.asarray(P, dtype=np.float32).reshape(-1, self.n_p)
        L = np.asarray(L, dtype=np.float32).reshape(-1, self.n_l)
        if len(P) != len(L):
            raise ValueError(f"{len(P)} point-cloud rows but {len(L)} language rows")
        h1p = _relu(P @ self.w1p + self.b1p)
        h1l = _relu(L @ self.w1l + self.b1l)
        h2 = _relu(h1p @ self.w2p.T + h1l @ self.w2l.T + self.b2p)
        return _relu(h2 @ self.w3.T + self.b3)

    # ---- search ------------------------------------------------------------------------------
    def query_batch(self, P: np.ndarray, L: np.ndarray, *, chunk: int = 4096) -> np.ndarray:
        """Library row of the best trajectory for each of B queries: (B,) int64."""
        x = self.embed_batch(P, L)
        if self._use_faiss():
            _, idx = self._faiss.search(x, 1)
            return idx[:, 0].astype(np.int64)
        out = np.empty(len(x), dtype=np.int64)
        for a in range(0, len(x), chunk):
            out[a : a + chunk] = np.argmax(x[a : a + chunk] @ self.library.T, axis=1)
        return out

    def query(self, p: np.ndarray, l: np.ndarray) -> int:  # noqa: E741
        """One dense query: p (Np,), l (Nl,) -> library row."""
        p = np.asarray(p, dtype=np.float32).ravel()
        l = np.asarray(l, dtype=np.float32).ravel()  # noqa: E741
        if p.shape[0] != self.n_p or l.shape[0] != self.n_l:
            raise ValueError(f"query needs p ({self.n_p},) and l ({self.n_l},)")
        pi = np.flatnonzero(p)
        li = np.flatnonzero(l)
        return self.query_sparse(pi, li, p[pi], l[li])

    def query_sparse(
        self,
        p_idx: np.ndarray,
        l_idx: np.ndarray,
        p_val: np.ndarray | None = None,
        l_val: np.ndarray | None = None,
    ) -> int:
        """The lean single query: indices of occupied voxels (int64) and of present words.

        ``p_val`` / ``l_val`` (float32) default to ones (binary occupancy / presence). No
        validation beyond what numba does: callers pass indices in range (see :meth:`query`).
        """
        if p_val is None:
            p_val = self._ones[: len(p_idx)]
        if l_val is None:
            l_val = self._ones[: len(l_idx)]
        best, _ = _query(
            self.w1p,
            self.b1p,
            p_idx,
            p_val,
            self.w1l,
            self.b1l,
            l_idx,
            l_val,
            self._w2pt,
            self._w2lt,
            self.b2p,
            self._w3t,
            self.b3,
            self._lib_t,
        )
        return int(best)

    def _use_faiss(self) -> bool:
        if len(self) < FAISS_MIN:
            return False
        if self._faiss is None:
            try:
                import faiss  # optional extra
            except ImportError:
                return False
            index = faiss.IndexFlatIP(self.library.shape[1])
            index.add(self.library)
            self._faiss = index
        return True


def warm_up(index: EmbeddingIndex) -> None:
    """Compile the single-query kernel (numba caches it on disk after the first time)."""
    index.query_sparse(np.zeros(1, dtype=np.int64), np.zeros(1, dtype=np.int64))
