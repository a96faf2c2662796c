"""DTW-MT, the paper's distance between manipulation trajectories (Section "Loss Function for
Manipulation Trajectory"), for one pair and as a fast parallel pairwise matrix.

Definition (docs/dtw-mt.md has the full story). For waypoints ``a``, ``b`` of two ``(m, 8)``
trajectories ``[g, tx, ty, tz, qx, qy, qz, qw]`` (part frame, metres):

    c(a, b) = w(a) w(b) (d_T / alpha_T + d_R / alpha_R) (1 + beta d_G)
    d_T = ||t_a - t_b||_2                       metres
    d_R = 2 acos(|q_a . q_b|)                   degrees (angle of the relative rotation)
    d_G = 1 if g_a != g_b else 0                (the paper prints 1(g_a = g_b): a typo; the
                                                 authors' tool penalises a mismatch)
    w(a) = exp(-gamma ||t_a||_2)                distance from the part-frame origin

with alpha_T = 0.0075 m, alpha_R = 3.75 degrees, beta = 1, gamma = 4. The DP matrix D has
D(1, 1) = c(1, 1), the first column/row D(i, 1) = sum_{k <= i} c(a_k, b_1) (the paper's
equation, ``first_row="paper"``) or, with ``first_row="tool"``, D(i, 1) = c(a_i, b_1) +
sum_{k < i} D(k, 1) (what the authors' released tool computes), and the inner cells
D(i, j) = c(a_i, b_j) + min(D(i-1, j-1), D(i-1, j), D(i, j-1)). The distance is
D(m_A, m_B) divided by the number of cells on the optimal warping path.

Warping path and ties: the path is the chain of the DP's own argmin choices, walked back from
(m_A, m_B). When two or three predecessors have exactly the same cost (duplicated waypoints,
zero costs), the one whose optimal path from (1, 1) is shorter wins, then the diagonal, then
(i-1, j), then (i, j-1). The normaliser is therefore the length of the shortest minimum-cost
path, which makes the distance exactly symmetric; without ties the path is the one tslearn
returns (same preference order).

Numerics: d_R is evaluated as ``4 asin(||q_a - s q_b|| / 2)`` with ``s = sign(q_a . q_b)``,
which equals ``2 acos(|q_a . q_b|)`` for unit quaternions but is exact near 0 (acos loses half
its digits there: 2 acos(1 - 2^-53) is 3e-8 rad, not 0), so equal trajectories score exactly
0. ``asin`` on its range [0, sin(pi/4)] is a fixed polynomial (relative error < 1e-15), which
lets the compiler vectorise the local-cost loop. The only fast-math flag is FMA contraction in
the local cost (ulp-level differences); the DP is plain IEEE arithmetic.

Speed: a numba kernel, parallel over pairs (``prange``), local costs computed on the fly for
strips of 4 rows (cache-resident tiles), the DP advanced 4 rows at a time so that 4
dependency chains overlap. Memory: the packed trajectories (linear in the number of
waypoints), the output, and per thread one ``m_A x m_B`` DP buffer for walking the path back.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, Literal, overload

import numba
import numpy as np
from numba import njit, prange

from ml.trajectory import validate

# Powers-of-y coefficients of g(y) = (asin(sqrt y) / sqrt y - 1) / y on y in [0, 1/2]:
# least-squares Chebyshev fit (400 nodes, degree 16) of the Taylor series, converted to
# powers. asin(h) = h + h * y * g(y), y = h^2; max relative error 4.4e-16 for h <= sin(pi/4).
_G0, _G1, _G2, _G3, _G4, _G5, _G6, _G7, _G8 = (
    0.16666666666666718,
    0.07499999999938775,
    0.04464285725683902,
    0.030381936007107688,
    0.022372487872761138,
    0.0173450056566019,
    0.014085198743013104,
    0.010259612154740206,
    0.019686609529330545,
)
_G9, _G10, _G11, _G12, _G13, _G14, _G15, _G16 = (
    -0.04725539238393175,
    0.2373089348674487,
    -0.6945575624023275,
    1.5648836903400085,
    -2.4627067172514705,
    2.65034266516689,
    -1.7319784859571532,
    0.5407003675685916,
)
_STRIP = 4  # DP rows advanced together
_PAD = 3  # spare columns after the packed data and in cost rows (see _cost_rows)


@dataclass(frozen=True)
class DTWParams:
    """DTW-MT parameters (paper footnote: 0.0075 m, 3.75 degrees, 1, 4).

    alpha_t: translation scale (m); alpha_r_deg: rotation scale (degrees); beta: gripper
    mismatch weight; gamma: waypoint weight decay (1/m); first_row: "paper" (the equation,
    default) or "tool" (the authors' released tool; see the module docstring).
    """

    alpha_t: float = 0.0075
    alpha_r_deg: float = 3.75
    beta: float = 1.0
    gamma: float = 4.0
    first_row: Literal["paper", "tool"] = "paper"

    def __post_init__(self) -> None:
        for key in ("alpha_t", "alpha_r_deg"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"DTWParams.{key} must be a positive number, got {value!r}")
        for key in ("beta", "gamma"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"DTWParams.{key} must be a number >= 0, got {value!r}")
        if self.first_row not in ("paper", "tool"):
            raise ValueError(
                f"DTWParams.first_row must be 'paper' or 'tool', got {self.first_row!r}"
            )


DEFAULT_PARAMS = DTWParams()


@njit(cache=True, inline="always", error_model="numpy")
def _asin(h: float) -> float:
    """asin(h) for h in [0, ~0.7072] by the polynomial above (no libm call: vectorisable)."""
    y = h * h
    p = _G16
    p = p * y + _G15
    p = p * y + _G14
    p = p * y + _G13
    p = p * y + _G12
    p = p * y + _G11
    p = p * y + _G10
    p = p * y + _G9
    p = p * y + _G8
    p = p * y + _G7
    p = p * y + _G6
    p = p * y + _G5
    p = p * y + _G4
    p = p * y + _G3
    p = p * y + _G2
    p = p * y + _G1
    p = p * y + _G0
    return h + h * (y * p)


@njit(cache=True, error_model="numpy")
def _columns(pb: np.ndarray, b0: int, mb: int) -> tuple[np.ndarray, ...]:
    """The 9 packed rows of trajectory b as 1-D views ``[b0, b0 + mb4)``, mb4 = mb rounded
    up to a multiple of 4 (the vector width; the up to 3 extra columns read the next
    trajectory or the ``_PAD`` spare columns, and what is computed from them is never used).

    Views indexed from 0 let the compiler see j >= 0: no negative-index wraparound, so the
    cost loop loads contiguous vectors instead of gathering element by element. Made once
    per pair, not once per strip."""
    e = b0 + ((mb + 3) & ~3)
    return (
        pb[0, b0:e], pb[1, b0:e], pb[2, b0:e], pb[3, b0:e], pb[4, b0:e],
        pb[5, b0:e], pb[6, b0:e], pb[7, b0:e], pb[8, b0:e],
    )  # fmt: skip


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def _cost_rows(
    pa: np.ndarray, a0: int, nrows: int, cols: tuple[np.ndarray, ...],
    kt: float, kr: float, beta: float, cost: np.ndarray,
) -> None:  # fmt: skip
    """cost[r, j] = c(a_{a0+r}, b_j) for r < nrows and every column of ``cols`` (from
    ``_columns``: b's rows tx, ty, tz, qx, qy, qz, qw, w, g)."""
    bx, by, bz, bqx, bqy, bqz, bqw, bwt, bg = cols
    mb = bx.shape[0]
    for r in range(nrows):
        k = a0 + r
        ax, ay, az = pa[0, k], pa[1, k], pa[2, k]
        qx, qy, qz, qw = pa[3, k], pa[4, k], pa[5, k], pa[6, k]
        wa, ga = pa[7, k], pa[8, k]
        row = cost[r]
        for j in range(mb):
            dx = ax - bx[j]
            dy = ay - by[j]
            dz = az - bz[j]
            d_t = math.sqrt(dx * dx + dy * dy + dz * dz)
            s = 1.0 if qx * bqx[j] + qy * bqy[j] + qz * bqz[j] + qw * bqw[j] >= 0.0 else -1.0
            ex = qx - s * bqx[j]
            ey = qy - s * bqy[j]
            ez = qz - s * bqz[j]
            ew = qw - s * bqw[j]
            half_chord = 0.5 * math.sqrt(ex * ex + ey * ey + ez * ez + ew * ew)
            grip = 1.0 + beta if ga != bg[j] else 1.0
            row[j] = wa * bwt[j] * (d_t * kt + _asin(half_chord) * kr) * grip


@njit(cache=True, error_model="numpy")
def _fill(
    pa: np.ndarray, a0: int, ma: int, pb: np.ndarray, b0: int, mb: int,
    kt: float, kr: float, beta: float, tool: bool, cost: np.ndarray, dmat: np.ndarray,
) -> float:  # fmt: skip
    """Fill the DP matrix ``dmat[:ma, :mb]`` for one pair; returns D(m_A, m_B)."""
    # Row 0.
    cols = _columns(pb, b0, mb)
    _cost_rows(pa, a0, 1, cols, kt, kr, beta, cost)
    acc = 0.0
    for j in range(mb):
        if tool:
            dmat[0, j] = cost[0, j] + acc
            acc += dmat[0, j]
        else:
            acc += cost[0, j]
            dmat[0, j] = acc
    col = dmat[0, 0]  # tool: sum of the first-column cells so far
    i = 1
    while i < ma:
        nr = min(_STRIP, ma - i)
        _cost_rows(pa, a0 + i, nr, cols, kt, kr, beta, cost)
        for r in range(nr):  # first column
            if tool:
                dmat[i + r, 0] = cost[r, 0] + col
                col += dmat[i + r, 0]
            else:
                dmat[i + r, 0] = dmat[i + r - 1, 0] + cost[r, 0]
        # Row views indexed by j in [0, mb): no negative-index wraparound checks.
        if nr == _STRIP:
            up, d0, d1, d2, d3 = dmat[i - 1], dmat[i], dmat[i + 1], dmat[i + 2], dmat[i + 3]
            c0, c1, c2, c3 = cost[0], cost[1], cost[2], cost[3]
            l0, l1, l2, l3 = d0[0], d1[0], d2[0], d3[0]
            for j in range(1, mb):
                v0 = c0[j] + min(min(up[j - 1], up[j]), l0)
                v1 = c1[j] + min(min(l0, v0), l1)
                v2 = c2[j] + min(min(l1, v1), l2)
                v3 = c3[j] + min(min(l2, v2), l3)
                d0[j] = v0
                d1[j] = v1
                d2[j] = v2
                d3[j] = v3
                l0, l1, l2, l3 = v0, v1, v2, v3
        else:
            for r in range(nr):
                up, cur, c = dmat[i + r - 1], dmat[i + r], cost[r]
                left = cur[0]
                for j in range(1, mb):
                    left = c[j] + min(min(up[j - 1], up[j]), left)
                    cur[j] = left
        i += nr
    return float(dmat[ma - 1, mb - 1])


@njit(cache=True, error_model="numpy")
def _lengths(dmat: np.ndarray, ma: int, mb: int, lmat: np.ndarray) -> None:
    """lmat[i, j] = cells on the shortest of the minimum-cost paths from (0, 0) to (i, j).

    Lexicographic (cost, length) DP over the filled ``dmat``; only needed when the walk back
    meets predecessors of equal cost (rare outside duplicated waypoints)."""
    for i in range(ma):
        for j in range(mb):
            if i == 0 and j == 0:
                n = 1
            elif i == 0:
                n = lmat[0, j - 1] + 1
            elif j == 0:
                n = lmat[i - 1, 0] + 1
            else:
                dg = dmat[i - 1, j - 1]
                up = dmat[i - 1, j]
                lf = dmat[i, j - 1]
                best = min(min(dg, up), lf)
                n = ma + mb
                if dg == best:
                    n = lmat[i - 1, j - 1]
                if up == best and lmat[i - 1, j] < n:
                    n = lmat[i - 1, j]
                if lf == best and lmat[i, j - 1] < n:
                    n = lmat[i, j - 1]
                n += 1
            lmat[i, j] = n


@njit(cache=True, error_model="numpy")
def _walk_back(dmat: np.ndarray, ma: int, mb: int, lmat: np.ndarray, path: np.ndarray) -> int:
    """Walk the DP's argmin choices back from (ma-1, mb-1); fill ``path`` (end first) when it
    has rows, and return the number of cells on the path.

    Among predecessors of equal cost the one with the shorter path wins (``_lengths``, run
    at the first such tie), then diagonal, (i-1, j), (i, j-1)."""
    i = ma - 1
    j = mb - 1
    n = 0
    store = path.shape[0] > 0
    have_lengths = False
    while i > 0 and j > 0:
        if store:
            path[n, 0] = i
            path[n, 1] = j
        n += 1
        dg = dmat[i - 1, j - 1]
        up = dmat[i - 1, j]
        lf = dmat[i, j - 1]
        best = min(min(dg, up), lf)
        if (dg == best) + (up == best) + (lf == best) > 1:  # rare: exact tie
            if not have_lengths:
                _lengths(dmat, ma, mb, lmat)
                have_lengths = True
            short = ma + mb
            if dg == best:
                short = lmat[i - 1, j - 1]
            if up == best:
                short = min(short, lmat[i - 1, j])
            if lf == best:
                short = min(short, lmat[i, j - 1])
            if dg == best and lmat[i - 1, j - 1] == short:
                di, dj = 1, 1
            elif up == best and lmat[i - 1, j] == short:
                di, dj = 1, 0
            else:
                di, dj = 0, 1
        else:
            # Exactly one predecessor is the minimum: diagonal moves both indices, (i-1, j)
            # only i, (i, j-1) only j. Written as selects, not branches.
            di = 1 if lf != best else 0
            dj = 1 if up != best else 0
        i -= di
        j -= dj
    while True:  # along the first row or column to (0, 0)
        if store:
            path[n, 0] = i
            path[n, 1] = j
        n += 1
        if i == 0 and j == 0:
            return n
        if i > 0:
            i -= 1
        else:
            j -= 1


@njit(cache=True, error_model="numpy")
def _one(
    pa: np.ndarray, a0: int, ma: int, pb: np.ndarray, b0: int, mb: int,
    kt: float, kr: float, beta: float, tool: bool,
    cost: np.ndarray, dmat: np.ndarray, lmat: np.ndarray, path: np.ndarray,
) -> tuple[float, int]:  # fmt: skip
    total = _fill(pa, a0, ma, pb, b0, mb, kt, kr, beta, tool, cost, dmat)
    return total, _walk_back(dmat, ma, mb, lmat, path)


@njit(cache=True, parallel=True, error_model="numpy")
def _pairwise_sym(
    p: np.ndarray, off: np.ndarray, maxm: int,
    kt: float, kr: float, beta: float, tool: bool, out: np.ndarray,
) -> None:  # fmt: skip
    """Upper triangle of the symmetric matrix, mirrored; rows r and n-1-r share one task."""
    n = off.shape[0] - 1
    nopath = np.empty((0, 2), dtype=np.int64)
    for t in prange((n + 1) // 2):
        cost = np.empty((_STRIP, maxm + _PAD))
        dmat = np.empty((maxm, maxm))
        lmat = np.empty((maxm, maxm), dtype=np.int64)
        for side in range(2):
            i = np.int64(t) if side == 0 else n - 1 - np.int64(t)
            if side == 1 and i == np.int64(t):
                break
            out[i, i] = 0.0
            a0 = off[i]
            ma = off[i + 1] - a0
            for j in range(i + 1, n):
                b0 = off[j]
                mb = off[j + 1] - b0
                total, length = _one(
                    p, a0, ma, p, b0, mb, kt, kr, beta, tool, cost, dmat, lmat, nopath
                )
                out[i, j] = total / length
                out[j, i] = out[i, j]


@njit(cache=True, parallel=True, error_model="numpy")
def _pairwise_rect(
    pa: np.ndarray, offa: np.ndarray, pb: np.ndarray, offb: np.ndarray, maxa: int, maxb: int,
    kt: float, kr: float, beta: float, tool: bool, out: np.ndarray,
) -> None:  # fmt: skip
    na = offa.shape[0] - 1
    nb = offb.shape[0] - 1
    nopath = np.empty((0, 2), dtype=np.int64)
    for i in prange(na):
        cost = np.empty((_STRIP, maxb + _PAD))
        dmat = np.empty((maxa, maxb))
        lmat = np.empty((maxa, maxb), dtype=np.int64)
        a0 = offa[i]
        ma = offa[i + 1] - a0
        for j in range(nb):
            b0 = offb[j]
            mb = offb[j + 1] - b0
            total, length = _one(
                pa, a0, ma, pb, b0, mb, kt, kr, beta, tool, cost, dmat, lmat, nopath
            )
            out[i, j] = total / length


@njit(cache=True, parallel=True, error_model="numpy")
def _group_sums(
    p: np.ndarray, off: np.ndarray, order: np.ndarray, bounds: np.ndarray, maxm: int,
    kt: float, kr: float, beta: float, tool: bool, out: np.ndarray,
) -> None:  # fmt: skip
    """out[i] = sum of DTW-MT from trajectory i to every member of its group (``order`` lists
    the trajectories group by group, group g at ``order[bounds[g]:bounds[g + 1]]``)."""
    nopath = np.empty((0, 2), dtype=np.int64)
    for g in prange(bounds.shape[0] - 1):
        lo = bounds[g]
        hi = bounds[g + 1]
        cost = np.empty((_STRIP, maxm + _PAD))
        dmat = np.empty((maxm, maxm))
        lmat = np.empty((maxm, maxm), dtype=np.int64)
        for x in range(lo, hi):
            out[order[x]] = 0.0
        for x in range(lo, hi):
            i = order[x]
            for y in range(x + 1, hi):
                j = order[y]
                total, length = _one(
                    p, off[i], off[i + 1] - off[i], p, off[j], off[j + 1] - off[j],
                    kt, kr, beta, tool, cost, dmat, lmat, nopath,
                )  # fmt: skip
                out[i] += total / length
                out[j] += total / length


@dataclass(frozen=True)
class Packed:
    """Trajectories validated once and laid out for the kernel.

    data ``(9, total waypoints + 3)`` float64: rows tx, ty, tz, qx, qy, qz, qw (unit
    quaternion), w = exp(-gamma ||t||), g, then 3 spare columns the kernel may read;
    offsets ``(n + 1,)`` int64 (trajectory k is columns ``offsets[k]:offsets[k + 1]``);
    gamma: the weight decay the rows were made with.
    Pass it to :func:`pairwise` / :func:`group_means` instead of a list to skip re-validating.
    """

    data: np.ndarray
    offsets: np.ndarray
    gamma: float

    def __len__(self) -> int:
        return len(self.offsets) - 1

    def take(self, indices: Any) -> Packed:
        """The trajectories at ``indices`` (in that order, repeats allowed)."""
        idx = np.asarray(indices, dtype=np.int64).reshape(-1)
        if len(idx) == 0 or idx.min() < 0 or idx.max() >= len(self):
            raise ValueError(f"Packed.take: indices must be in [0, {len(self)}) and non-empty")
        starts = self.offsets[idx]
        lengths = self.offsets[idx + 1] - starts
        offsets = np.zeros(len(idx) + 1, dtype=np.int64)
        np.cumsum(lengths, out=offsets[1:])
        cols = np.repeat(starts - offsets[:-1], lengths) + np.arange(offsets[-1])
        return Packed(_padded(self.data[:, cols]), offsets, self.gamma)


def pack(trajs: Sequence[Any], *, params: DTWParams = DEFAULT_PARAMS, name: str = "A") -> Packed:
    """Validate ``trajs`` (each ``(m, 8)``) and pack them; ValueError names ``name[i]``."""
    data, offsets = _pack(trajs, params.gamma, name)
    return Packed(data, offsets, float(params.gamma))


def _as_packed(trajs: Sequence[Any] | Packed, params: DTWParams, name: str) -> Packed:
    if isinstance(trajs, Packed):
        if trajs.gamma != params.gamma:
            raise ValueError(f"{name}: packed with gamma={trajs.gamma}, params say {params.gamma}")
        return trajs
    return pack(trajs, params=params, name=name)


def _pack(trajs: Sequence[Any], gamma: float, name: str) -> tuple[np.ndarray, np.ndarray]:
    """Validate and pack trajectories column-wise: rows tx, ty, tz, qx, qy, qz, qw (unit),
    w = exp(-gamma ||t||), g; shape (9, total waypoints + _PAD). Offsets (n + 1,) int64."""
    arrays = [validate(t, name=f"{name}[{i}]") for i, t in enumerate(trajs)]
    if not arrays:
        raise ValueError(f"{name}: no trajectories")
    flat = np.concatenate(arrays)
    packed = np.empty((9, len(flat)))
    packed[0:7] = flat[:, 1:8].T
    packed[7] = np.exp(-gamma * np.linalg.norm(flat[:, 1:4], axis=1))
    packed[8] = flat[:, 0]
    off = np.zeros(len(arrays) + 1, dtype=np.int64)
    np.cumsum([len(a) for a in arrays], out=off[1:])
    return _padded(packed), off


def _padded(data: np.ndarray) -> np.ndarray:
    """``data (9, n)`` plus ``_PAD`` spare columns of a harmless waypoint (origin, identity,
    open), C-contiguous; the kernel may read them but never uses what it computes from them."""
    out = np.zeros((9, data.shape[1] + _PAD))
    out[:, : data.shape[1]] = data
    out[6, data.shape[1] :] = 1.0  # qw
    out[7, data.shape[1] :] = 1.0  # weight
    return out


def _scales(params: DTWParams) -> tuple[float, float, float, bool]:
    # d_R (deg) / alpha_R = 4 asin(half chord) * (180 / pi) / alpha_R
    kr = 4.0 * (180.0 / math.pi) / params.alpha_r_deg
    return 1.0 / params.alpha_t, kr, float(params.beta), params.first_row == "tool"


def local_cost_matrix(a: Any, b: Any, *, params: DTWParams = DEFAULT_PARAMS) -> np.ndarray:
    """The local costs ``c(a_i, b_j)``, shape ``(m_A, m_B)`` float64 (same kernel as DTW-MT)."""
    pa, oa = _pack([a], params.gamma, "a")
    pb, ob = _pack([b], params.gamma, "b")
    kt, kr, beta, _ = _scales(params)
    ma, mb = int(oa[1]), int(ob[1])
    cost = np.empty((ma, mb + _PAD))
    _cost_rows(pa, 0, ma, _columns(pb, 0, mb), kt, kr, beta, cost)
    return cost[:, :mb].copy()


@overload
def dtw_mt(
    a: Any, b: Any, *, params: DTWParams = ..., return_path: Literal[False] = False
) -> float: ...
@overload
def dtw_mt(
    a: Any, b: Any, *, params: DTWParams = ..., return_path: Literal[True]
) -> tuple[float, np.ndarray]: ...
def dtw_mt(
    a: Any, b: Any, *, params: DTWParams = DEFAULT_PARAMS, return_path: bool = False
) -> float | tuple[float, np.ndarray]:
    """DTW-MT between two trajectories ``(m_A, 8)`` and ``(m_B, 8)``; lengths may differ.

    Returns the distance (dimensionless; 1 is about 7.5 mm or 3.75 degrees of error at the
    part origin), and with ``return_path`` also the warping path ``(k, 2)`` int64 of index
    pairs from (0, 0) to (m_A - 1, m_B - 1). ValueError on malformed input.
    """
    pa, oa = _pack([a], params.gamma, "a")
    pb, ob = _pack([b], params.gamma, "b")
    ma, mb = int(oa[1]), int(ob[1])
    kt, kr, beta, tool = _scales(params)
    cost = np.empty((_STRIP, mb + _PAD))
    dmat = np.empty((ma, mb))
    lmat = np.empty((ma, mb), dtype=np.int64)
    path = np.empty((ma + mb - 1, 2), dtype=np.int64)
    total, length = _one(pa, 0, ma, pb, 0, mb, kt, kr, beta, tool, cost, dmat, lmat, path)
    value = float(total / length)
    if return_path:
        return value, path[:length][::-1].copy()
    return value


def pairwise(
    A: Sequence[Any] | Packed,
    B: Sequence[Any] | Packed | None = None,
    *,
    params: DTWParams = DEFAULT_PARAMS,
    dtype: Any = np.float64,
    threads: int | None = None,
) -> np.ndarray:
    """All DTW-MT values between the trajectories of ``A`` and of ``B``: ``(len A, len B)``.

    With ``B`` None, the symmetric ``(len A, len A)`` matrix with a zero diagonal, each
    unordered pair computed once. ``A`` / ``B`` are lists of ``(m, 8)`` arrays or
    :class:`Packed`. ``dtype`` float64 (default) or float32 for the output; ``threads`` caps
    numba's worker threads for this call (default: all). Entry (i, j) equals
    ``dtw_mt(A[i], B[j])`` exactly.
    """
    out_dtype = np.dtype(dtype)
    if out_dtype not in (np.float32, np.float64):
        raise ValueError(f"pairwise: dtype must be float32 or float64, got {out_dtype}")
    kt, kr, beta, tool = _scales(params)
    pa = _as_packed(A, params, "A")
    pb = None if B is None else _as_packed(B, params, "B")
    maxa = int(np.diff(pa.offsets).max())
    with (
        _threads(threads),
        numba.parallel_chunksize(_chunk(len(pa) // 2 if pb is None else len(pa))),
    ):
        if pb is None:
            out = np.empty((len(pa), len(pa)), dtype=out_dtype)
            _pairwise_sym(pa.data, pa.offsets, maxa, kt, kr, beta, tool, out)
        else:
            maxb = int(np.diff(pb.offsets).max())
            out = np.empty((len(pa), len(pb)), dtype=out_dtype)
            _pairwise_rect(
                pa.data, pa.offsets, pb.data, pb.offsets, maxa, maxb, kt, kr, beta, tool, out
            )
    return out


def group_means(
    A: Sequence[Any] | Packed,
    groups: Any,
    *,
    params: DTWParams = DEFAULT_PARAMS,
    threads: int | None = None,
) -> np.ndarray:
    """Mean DTW-MT of each trajectory to the members of its own group, itself included.

    ``groups (n,)`` non-negative integer labels. Returns ``(n,)`` float64: for trajectory i in
    group G, ``1/|G| sum_{j in G} DTW-MT(A[i], A[j])`` (the paper's tau* criterion, Section
    "Label Noise"); 0 for a group of one. Only within-group pairs are computed, in parallel
    over groups.
    """
    pa = _as_packed(A, params, "A")
    labels = np.asarray(groups)
    if labels.shape != (len(pa),) or not np.issubdtype(labels.dtype, np.integer):
        raise ValueError(f"group_means: groups must be ({len(pa)},) integers, got {labels.shape}")
    if labels.min() < 0:
        raise ValueError("group_means: group labels must be >= 0")
    order = np.argsort(labels, kind="stable").astype(np.int64)
    bounds = np.searchsorted(labels[order], np.arange(int(labels.max()) + 2)).astype(np.int64)
    kt, kr, beta, tool = _scales(params)
    sums = np.zeros(len(pa))
    with _threads(threads), numba.parallel_chunksize(_chunk(len(bounds) - 1)):
        _group_sums(
            pa.data, pa.offsets, order, bounds, int(np.diff(pa.offsets).max()),
            kt, kr, beta, tool, sums,
        )  # fmt: skip
    counts = np.bincount(labels)
    out: np.ndarray = sums / counts[labels]
    return out


def _chunk(tasks: int) -> int:
    """Rows per dynamically scheduled chunk: about 16 chunks per thread, so that both cores
    stay busy on a shared machine where a static half-and-half split would wait."""
    return max(1, tasks // (16 * numba.get_num_threads()))


@contextmanager
def _threads(threads: int | None) -> Iterator[None]:
    previous = numba.get_num_threads()
    if threads is not None:
        limit = int(numba.config.NUMBA_NUM_THREADS)  # type: ignore[attr-defined]
        if not 1 <= threads <= limit:
            raise ValueError(f"threads must be in 1..{limit}, got {threads}")
        numba.set_num_threads(threads)
    try:
        yield
    finally:
        numba.set_num_threads(previous)
