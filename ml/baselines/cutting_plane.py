"""1-slack cutting-plane training of a structural SVM (Joachims, Finley and Yu 2009).

Solves  min_w  1/2 |w|^2 + C xi  s.t. for every joint labelling  yhat:
        w . (1/n) sum_i [psi_i(y_i) - psi_i(yhat_i)]  >=  (1/n) sum_i Delta_i(yhat_i) - xi
by repeatedly adding the most violated constraint, found by loss-augmented inference
(``oracle(w) -> (g, b)``: the mean feature difference and the mean loss of
``yhat_i = argmax_y Delta_i(y) + w . psi_i(y)``), and re-solving the small dual QP

        max_a  a . b - 1/2 a^T G a    s.t.  a >= 0,  sum(a) <= C,     w = sum_c a_c g_c

over the working set (accelerated projected gradient; at most ``max_iter`` rows). Stops when
the new constraint is violated by no more than ``eps`` beyond the current slack, or after
``max_iter`` constraints (bounded training time).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

Oracle = Callable[[np.ndarray], tuple[np.ndarray, float]]


def _project(a: np.ndarray, C: float) -> np.ndarray:
    """Euclidean projection onto {a >= 0, sum(a) <= C}."""
    clipped = np.clip(a, 0.0, None)
    if clipped.sum() <= C:
        return clipped
    u = np.sort(a)[::-1]  # projection onto the simplex of radius C (Duchi et al. 2008)
    css = np.cumsum(u) - C
    k = np.nonzero(u - css / np.arange(1, len(u) + 1) > 0)[0][-1]
    return np.clip(a - css[k] / (k + 1), 0.0, None)


def _solve_dual(
    G: np.ndarray, b: np.ndarray, C: float, start: np.ndarray, iters: int = 200
) -> np.ndarray:
    """Accelerated projected gradient (FISTA) on the dual; G is small (one row per constraint)."""
    lip = max(float(np.linalg.eigvalsh(G)[-1]), 1e-12)
    a = _project(start, C)
    y, t = a.copy(), 1.0
    for _ in range(iters):
        a_next = _project(y + (b - G @ y) / lip, C)
        t_next = (1.0 + np.sqrt(1.0 + 4.0 * t * t)) / 2.0
        y = a_next + ((t - 1.0) / t_next) * (a_next - a)
        if np.max(np.abs(a_next - a)) < 1e-10:
            a = a_next
            break
        a, t = a_next, t_next
    return a


def train(
    oracle: Oracle,
    dim: int,
    *,
    C: float,
    max_iter: int = 60,
    eps: float = 1e-2,
    w0: np.ndarray | None = None,
) -> tuple[np.ndarray, int]:
    """Weights ``w (dim,)`` and the number of constraints added."""
    w = np.zeros(dim) if w0 is None else np.asarray(w0, dtype=np.float64).copy()
    gs: list[np.ndarray] = []
    bs: list[float] = []
    alpha = np.zeros(0)
    for _ in range(max_iter):
        g, b = oracle(w)
        xi = max(0.0, max((bb - w @ gg for gg, bb in zip(gs, bs, strict=True)), default=0.0))
        if b - w @ g <= xi + eps:
            break
        gs.append(g)
        bs.append(b)
        Gm = np.array(gs)
        alpha = _solve_dual(Gm @ Gm.T, np.array(bs), C, np.append(alpha, 0.0))
        w = alpha @ Gm
    return w, len(gs)
