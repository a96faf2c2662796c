"""Nearest-trajectory search in the joint embedding (paper, "Inference" and "Does embedding
improve efficiency?").

Every library trajectory is embedded into h3 once (``library (K, M)``). A query embeds one
(point cloud, instruction) pair with Phi_P,L and returns the library row with the largest dot
product, exactly:

    argmax_k  Phi_P,L(p, l) . library[k]

Three paths, all exact and equal (ties and float32 rounding aside):

- :meth:`EmbeddingIndex.query_sparse` (the lean single query): one compiled numba call, see
  :func:`_query`.
- :meth:`EmbeddingIndex.query_batch`: dense (B, Np), (B, Nl) inputs, BLAS matrix products.
- faiss (optional extra ``faiss``, imported lazily): an exact inner-product index
  (``IndexFlatIP``) for the library scan once it holds ``faiss_min`` (default
  :data:`FAISS_MIN`) trajectories or more, when faiss is installed; both query paths use it.

The weights come from an ``ml.model.EmbeddingNet`` (the input masks are folded into the first
layers, the trajectory tower is not needed at query time).

Where a single query's time goes (fold 0 of the paper-sized synthetic bundle, 982-trajectory
library, one CPU thread, microseconds of a 5.6 total): Python wrapper 0.2 and numba dispatch
of the six array arguments 0.6; scratch 0.15; first layers 1.3 (105 occupied voxels x 150,
4 words x 175); h2 1.4 (155 positive h1 units x 100, with their compaction); h3 0.25 (31 x 50);
library scan 0.9 (12 positive h3 units x 982); max and first argmax 0.8. About 46 k
multiply-adds over 170 kB of weight rows read from L2: the query is bound by memory traffic
and per-call overheads, not by arithmetic. Before these changes (one axpy per row, ten weight
arguments, a branch per unit, a scalar argmax) the same query took 7.9.

Measured and not kept: 16-wide output tiles (numba does not keep them in registers: 3-5x
slower), dense per-trajectory dot products for the scan (4x slower than the sparse row sums),
padding rows to 16 or 32 lanes (no gain over 8). Not built: norm-ordered early stopping of the
scan, since its exact bound ||h3|| ||e_k|| >= best still admits 40-96 % of the library on
these queries (at most a quarter of the 0.9 us scan saved, before the cost of blocking it).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit

FAISS_MIN = 100_000
PAD = 8  # float32 lanes of one AVX register: every row of the packed weights is padded to it

# Layout of ``dims``, the int64 description of the packed float32 buffer ``W`` (see
# ``EmbeddingIndex._pack``): sizes first, then the offset of each block in ``W``.
_NP, _NL, _N1P, _N1L, _N2, _M, _K, _KP = range(8)  # sizes; N1p..M and Kp padded to PAD
_O_W1P, _O_W1L, _O_W2P, _O_W2L, _O_W3, _O_LIB, _O_B = range(8, 15)  # offsets into W
_M0 = 15  # M unpadded (the library's width)
_NO_VALUES = np.empty(0, dtype=np.float32)  # "every value is 1" (binary occupancy, presence)


@njit(cache=True, fastmath=True, nogil=True, inline="always")
def _rows_val(y, W, o, idx, val):
    """y += sum_a val[a] * w[idx[a]], w the (rows, len(y)) block of W at offset ``o``.

    Four rows per pass over ``y``: one load and one store of ``y`` per four weight rows, which
    beats a row-at-a-time axpy by about 1.4x here (the loop is store-bound otherwise). Rows
    are 1-D slices of W at computed offsets: no 2-D reshape per call.
    """
    n, c = idx.shape[0], y.shape[0]
    a = 0
    while a + 4 <= n:
        r0, r1, r2, r3 = o + idx[a] * c, o + idx[a + 1] * c, o + idx[a + 2] * c, o + idx[a + 3] * c
        x0, x1, x2, x3 = W[r0 : r0 + c], W[r1 : r1 + c], W[r2 : r2 + c], W[r3 : r3 + c]
        v0, v1, v2, v3 = val[a], val[a + 1], val[a + 2], val[a + 3]
        for i in range(c):
            y[i] += (v0 * x0[i] + v1 * x1[i]) + (v2 * x2[i] + v3 * x3[i])
        a += 4
    while a < n:
        r0, v0 = o + idx[a] * c, val[a]
        x0 = W[r0 : r0 + c]
        for i in range(c):
            y[i] += v0 * x0[i]
        a += 1


@njit(cache=True, fastmath=True, nogil=True, inline="always")
def _rows_unit(y, W, o, idx):
    """y += sum_a w[idx[a]] (binary inputs), as :func:`_rows_val`."""
    n, c = idx.shape[0], y.shape[0]
    a = 0
    while a + 4 <= n:
        r0, r1, r2, r3 = o + idx[a] * c, o + idx[a + 1] * c, o + idx[a + 2] * c, o + idx[a + 3] * c
        x0, x1, x2, x3 = W[r0 : r0 + c], W[r1 : r1 + c], W[r2 : r2 + c], W[r3 : r3 + c]
        for i in range(c):
            y[i] += (x0[i] + x1[i]) + (x2[i] + x3[i])
        a += 4
    while a < n:
        r0 = o + idx[a] * c
        x0 = W[r0 : r0 + c]
        for i in range(c):
            y[i] += x0[i]
        a += 1


@njit(cache=True, fastmath=True, nogil=True, inline="always")
def _rows(y, W, o, idx, val):
    """y += sum_a val[a] * w[idx[a]]; ``val`` empty means all ones."""
    if val.shape[0] == 0:
        _rows_unit(y, W, o, idx)
    else:
        _rows_val(y, W, o, idx, val)


@njit(cache=True, fastmath=True, nogil=True, inline="always")
def _positive(x, idx, val):
    """Compact the positive entries of ``x`` (its ReLU's support) into idx, val; their count."""
    c = 0
    for i in range(x.shape[0]):  # branch-free: about half the units are positive, at random
        idx[c] = i
        val[c] = x[i]
        c += x[i] > 0.0
    return c


@njit(cache=True, fastmath=True, nogil=True, inline="always")
def _layers(W, dims, p_idx, p_val, l_idx, l_val, s, ib):
    """Phi_P,L of one sparse query into the scratch ``s``; returns the offset of h3 in it.

    ``s`` holds [h1p | h1l | h2 | h3 | compacted values] (padded sizes), ``ib`` the compacted
    indices. h1 and h2 start as their biases; each layer sums the weight rows of its positive
    inputs (the ReLU), so pre-activations never need clipping except h3's.
    """
    n1p, n1l, n2, m = dims[_N1P], dims[_N1L], dims[_N2], dims[_M]
    a1, a2, a3, a4 = n1p, n1p + n1l, n1p + n1l + n2, n1p + n1l + n2 + m
    ob = dims[_O_B]
    for j in range(a4):
        s[j] = W[ob + j]
    vb = s[a4:]
    _rows(s[:a1], W, dims[_O_W1P], p_idx, p_val)
    _rows(s[a1:a2], W, dims[_O_W1L], l_idx, l_val)
    # w2p.T and w2l.T are consecutive in W, as h1p and h1l are in s: one (N1p + N1l, N2) layer
    c = _positive(s[:a2], ib, vb)
    _rows(s[a2:a3], W, dims[_O_W2P], ib[:c], vb[:c])
    c = _positive(s[a2:a3], ib, vb)
    _rows(s[a3:a4], W, dims[_O_W3], ib[:c], vb[:c])
    for j in range(a3, a4):
        s[j] = max(s[j], 0.0)
    return a3


@njit(cache=True, fastmath=True, nogil=True)
def _embed_one(W, dims, p_idx, p_val, l_idx, l_val):
    """h3 (M,) of one sparse query (the faiss path scans the library itself)."""
    n = dims[_N1P] + dims[_N1L]
    s = np.empty(2 * n + dims[_N2] + dims[_M], dtype=np.float32)
    ib = np.empty(n, dtype=np.int64)
    a3 = _layers(W, dims, p_idx, p_val, l_idx, l_val, s, ib)
    return s[a3 : a3 + dims[_M0]].copy()


@njit(cache=True, fastmath=True, nogil=True, inline="always")
def _first_argmax(x, lanes):
    """The first index of the maximum of x, as ``np.argmax``.

    The maximum is taken in ``len(lanes)`` running lanes (which vectorises: a plain running max,
    or np.argmax, compiles to a compare-and-branch per element, 1.1-1.4 us over 982 scores
    against 0.4), then the first index holding it is searched.
    """
    w = lanes.shape[0]
    lanes[:] = x[0]
    end = x.shape[0] - x.shape[0] % w
    for j in range(0, end, w):
        for i in range(w):
            lanes[i] = x[j + i] if x[j + i] > lanes[i] else lanes[i]
    best = lanes[0]
    for i in range(1, w):
        best = lanes[i] if lanes[i] > best else best
    for j in range(end, x.shape[0]):
        best = x[j] if x[j] > best else best
    for j in range(x.shape[0]):
        if x[j] == best:
            return j
    return 0


@njit(cache=True, fastmath=True, nogil=True)
def _query(W, dims, p_idx, p_val, l_idx, l_val):
    """One exact query: the library row argmax_k h3 . library[k].

    Every layer is a sum of weight rows over the inputs that are non-zero: the occupied voxels
    and present words for the first layers (``p_idx``/``l_idx`` with values ``p_val``/``l_val``,
    empty meaning ones), then the units a ReLU left positive (a third to a half of h1 and h2, a
    quarter of h3 on trained weights). The scores are the rows of library.T for the positive
    h3 units, and the argmax takes the first maximum, as ``np.argmax``. Two scratch
    allocations per call and no shared state, so concurrent calls (the GIL is released) are
    safe.
    """
    n = dims[_N1P] + dims[_N1L]
    a4 = n + dims[_N2] + dims[_M]
    s = np.empty(a4 + n + dims[_KP], dtype=np.float32)
    ib = np.empty(n, dtype=np.int64)
    a3 = _layers(W, dims, p_idx, p_val, l_idx, l_val, s, ib)
    scores = s[a4 + n :]
    scores[:] = 0.0
    vb = s[a4 : a4 + n]
    c = _positive(s[a3:a4], ib, vb)
    _rows(scores, W, dims[_O_LIB], ib[:c], vb[:c])
    return _first_argmax(scores[: dims[_K]], vb[:PAD])


def _relu(x: np.ndarray) -> np.ndarray:
    return np.maximum(x, 0.0, out=x)


def _pad(a: np.ndarray, rows: int, cols: int) -> np.ndarray:
    out = np.zeros((rows, cols), dtype=np.float32)
    out[: a.shape[0], : a.shape[1]] = a
    return out


def _up(n: int) -> int:
    return -(-n // PAD) * PAD


@dataclass
class EmbeddingIndex:
    """Phi_P,L weights (float32, masks folded in) and the pre-embedded library.

    ``faiss_min``: the library size from which the scan goes through faiss (when installed);
    read at construction.
    """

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
    faiss_min: int = FAISS_MIN
    _faiss: Any = None

    def __post_init__(self) -> None:
        for name in ("w1p", "b1p", "w1l", "b1l", "w2p", "b2p", "w2l", "w3", "b3", "library"):
            setattr(self, name, np.ascontiguousarray(getattr(self, name), dtype=np.float32))
        if len(self.library) == 0:
            raise ValueError("the library has no trajectory")
        if self.library.shape[1] != self.w3.shape[0]:
            raise ValueError("library embeddings and the network's h3 size differ")
        self._W, self._dims = self._pack()
        self._large = len(self.library) >= self.faiss_min  # faiss's turn, when installed

    def _pack(self) -> tuple[np.ndarray, np.ndarray]:
        """One contiguous float32 buffer for :func:`_query` and its int64 layout ``dims``.

        Blocks, each a row per input unit (so a layer is a sum of rows over active inputs)
        and every row padded with zeros to a multiple of :data:`PAD` (padded units stay 0,
        padded library columns are never candidates): w1p (Np, N1p), w1l (Nl, N1l),
        w2p.T (N1p, N2), w2l.T (N1l, N2), w3.T (N2, M), library.T (M, Kp), then the biases
        [b1p | b1l | b2p | b3]. Two arguments instead of ten keep numba's per-call dispatch
        short (about 75 ns per array argument).
        """
        n_p, n_l = self.n_p, self.n_l
        n1p, n1l, n2, m = (
            _up(self.w1p.shape[1]),
            _up(self.w1l.shape[1]),
            _up(len(self.w2p)),
            _up(len(self.w3)),
        )
        k = len(self.library)
        kp = _up(k)
        blocks = [
            _pad(self.w1p, n_p, n1p),
            _pad(self.w1l, n_l, n1l),
            _pad(self.w2p.T, n1p, n2),
            _pad(self.w2l.T, n1l, n2),
            _pad(self.w3.T, n2, m),
            _pad(self.library.T, m, kp),
            np.concatenate(
                [
                    _pad(b[None], 1, n)[0]
                    for b, n in ((self.b1p, n1p), (self.b1l, n1l), (self.b2p, n2), (self.b3, m))
                ]
            )[None],
        ]
        offsets = np.cumsum([0] + [b.size for b in blocks])[:-1]
        dims = np.array(
            [n_p, n_l, n1p, n1l, n2, m, k, kp, *offsets, self.library.shape[1]], dtype=np.int64
        )
        return np.concatenate([b.ravel() for b in blocks]), dims

    @classmethod
    def from_net(
        cls, net: Any, library: np.ndarray, *, faiss_min: int = FAISS_MIN
    ) -> EmbeddingIndex:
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
            faiss_min=faiss_min,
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
        faiss_index = self._faiss_index()
        if faiss_index is not None:
            _, idx = faiss_index.search(x, 1)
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
        pv = _NO_VALUES if p_val is None else p_val
        lv = _NO_VALUES if l_val is None else l_val
        if self._large:
            faiss_index = self._faiss_index()
            if faiss_index is not None:
                x = _embed_one(self._W, self._dims, p_idx, pv, l_idx, lv)
                _, idx = faiss_index.search(x[None], 1)
                return int(idx[0, 0])
        return int(_query(self._W, self._dims, p_idx, pv, l_idx, lv))

    def _faiss_index(self) -> Any:
        """The faiss ``IndexFlatIP`` over the library (built once), or None below ``faiss_min``
        or without faiss installed."""
        if len(self) < self.faiss_min:
            return None
        if self._faiss is None:
            try:
                import faiss  # optional extra
            except ImportError:
                self._faiss = False  # not installed: the numba / BLAS scan, no retry per call
                return None
            index = faiss.IndexFlatIP(self.library.shape[1])
            index.add(self.library)
            self._faiss = index
        return self._faiss or None


def warm_up(index: EmbeddingIndex) -> None:
    """Compile the single-query kernel (numba caches it on disk after the first time)."""
    index.query_sparse(np.zeros(1, dtype=np.int64), np.zeros(1, dtype=np.int64))
