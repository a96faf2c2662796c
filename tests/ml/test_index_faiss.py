"""ml/index.py: the faiss path (optional extra ``faiss``, installed by the ``test`` extra).

faiss-cpu ships a CPU wheel for every supported Python, so the test extra installs it and these
tests always run; a missing faiss is a broken test install, not a reason to skip.
"""

from __future__ import annotations

import faiss
import numpy as np
import torch

from ml.index import FAISS_MIN, EmbeddingIndex
from ml.model import EmbeddingConfig, EmbeddingNet


def _net_and_library(k: int, seed: int = 0) -> tuple[EmbeddingNet, np.ndarray]:
    torch.manual_seed(seed)
    net = EmbeddingNet(EmbeddingConfig(n_p=200, n_l=30))
    with torch.no_grad():
        library = net.embed_traj(torch.rand(k, 150)).numpy()
    return net, library


def _queries(n: int, seed: int = 1) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    P = (rng.random((n, 200)) < 0.1).astype(np.float32)
    L = (rng.random((n, 30)) < 0.2).astype(np.float32)
    return P, L


def test_faiss_path_matches_the_exact_scan() -> None:
    net, library = _net_and_library(k=1500)
    exact = EmbeddingIndex.from_net(net, library)  # 1500 < FAISS_MIN: numba / BLAS scan
    via_faiss = EmbeddingIndex.from_net(net, library, faiss_min=1000)
    P, L = _queries(60)
    want = np.argmax(exact.embed_batch(P, L) @ library.T, axis=1)
    assert exact.query_batch(P, L).tolist() == want.tolist()
    assert exact._faiss is None  # below the threshold faiss is never built

    assert via_faiss.query_batch(P, L).tolist() == want.tolist()
    assert isinstance(via_faiss._faiss, faiss.IndexFlatIP)
    assert via_faiss._faiss.ntotal == 1500
    single = [via_faiss.query_sparse(np.flatnonzero(P[i]), np.flatnonzero(L[i])) for i in range(60)]
    assert single == want.tolist()
    assert [via_faiss.query(P[i], L[i]) for i in range(60)] == want.tolist()


def test_default_threshold_is_the_issue_s_100k() -> None:
    assert FAISS_MIN == 100_000
    net, library = _net_and_library(k=50)
    assert EmbeddingIndex.from_net(net, library).faiss_min == FAISS_MIN
