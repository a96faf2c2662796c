"""ml/index.py: every search path equals brute force over the embedded library."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from ml.index import EmbeddingIndex
from ml.model import EmbeddingConfig, EmbeddingNet


def _index(seed: int = 0, k: int = 300) -> tuple[EmbeddingNet, EmbeddingIndex]:
    torch.manual_seed(seed)
    net = EmbeddingNet(EmbeddingConfig(n_p=200, n_l=30))
    with torch.no_grad():
        net.pl.in_mask_l[5] = 0.0  # a word never seen in training
        library = net.embed_traj(torch.rand(k, 150)).numpy()
    return net, EmbeddingIndex.from_net(net, library)


def _brute(net: EmbeddingNet, lib: np.ndarray, P: np.ndarray, L: np.ndarray) -> np.ndarray:
    with torch.no_grad():
        x = net.embed_pl(torch.as_tensor(P), torch.as_tensor(L)).numpy()
    return np.argmax(x @ lib.T, axis=1)


def test_batch_single_and_sparse_match_brute_force() -> None:
    net, index = _index()
    rng = np.random.default_rng(1)
    P = (rng.random((40, 200)) < 0.1).astype(np.float32)
    L = (rng.random((40, 30)) < 0.2).astype(np.float32)
    want = _brute(net, index.library, P, L)
    with torch.no_grad():
        emb = net.embed_pl(torch.as_tensor(P), torch.as_tensor(L)).numpy()
    np.testing.assert_allclose(index.embed_batch(P, L), emb, rtol=1e-5, atol=1e-5)
    assert index.query_batch(P, L).tolist() == want.tolist()
    assert [index.query(P[i], L[i]) for i in range(40)] == want.tolist()
    sparse = [index.query_sparse(np.flatnonzero(P[i]), np.flatnonzero(L[i])) for i in range(40)]
    assert sparse == want.tolist()


def test_non_binary_inputs_on_the_sparse_path() -> None:
    net, index = _index(seed=2)
    rng = np.random.default_rng(3)
    P = (rng.random((10, 200)) < 0.1) * rng.random((10, 200))
    L = (rng.random((10, 30)) < 0.3) * 2.0
    want = _brute(net, index.library, P.astype(np.float32), L.astype(np.float32))
    got = [index.query(P[i], L[i]) for i in range(10)]
    assert got == want.tolist()


def test_bad_queries_are_refused() -> None:
    _, index = _index()
    with pytest.raises(ValueError, match="query needs"):
        index.query(np.zeros(5), np.zeros(30))
    with pytest.raises(ValueError, match="point-cloud rows"):
        index.query_batch(np.zeros((2, 200)), np.zeros((3, 30)))
    with pytest.raises(ValueError, match="no trajectory"):
        EmbeddingIndex.from_net(EmbeddingNet(EmbeddingConfig(n_p=4, n_l=4)), np.zeros((0, 50)))


def test_padding_never_wins_and_sizes_off_the_lane_width() -> None:
    # negative library rows: the zero-padded score columns (K rounded up to PAD) would beat
    # every real trajectory if the argmax looked at them; odd layer sizes exercise the padding
    torch.manual_seed(4)
    net = EmbeddingNet(EmbeddingConfig(n_p=37, n_l=11, h1_p=13, h1_l=7, h2_pl=9, h3=5))
    rng = np.random.default_rng(5)
    library = -rng.random((21, 5)).astype(np.float32)
    index = EmbeddingIndex.from_net(net, library)
    P = (rng.random((30, 37)) < 0.3).astype(np.float32)
    L = (rng.random((30, 11)) < 0.3).astype(np.float32)
    want = _brute(net, library, P, L)
    assert [index.query(P[i], L[i]) for i in range(30)] == want.tolist()
    assert index.query_batch(P, L).tolist() == want.tolist()


def test_value_arrays_and_four_row_blocks() -> None:
    # 0..9 occupied voxels: every remainder of the four-rows-per-pass loop, with and without
    # explicit values
    net, index = _index(seed=6)
    rng = np.random.default_rng(7)
    for n_occ in range(10):
        p = np.zeros(200, dtype=np.float32)
        occ = rng.choice(200, n_occ, replace=False)
        p[occ] = rng.random(n_occ).astype(np.float32) + 0.5
        lang = (rng.random(30) < 0.2).astype(np.float32)
        want = int(_brute(net, index.library, p[None], lang[None])[0])
        pi, li = np.flatnonzero(p), np.flatnonzero(lang)
        assert index.query_sparse(pi, li, p[pi], lang[li]) == want
        binary = (p > 0).astype(np.float32)
        want_b = int(_brute(net, index.library, binary[None], lang[None])[0])
        assert index.query_sparse(pi, li) == want_b


def test_concurrent_single_queries_agree() -> None:
    # the kernel releases the GIL and keeps its scratch per call: threads may share an index
    from concurrent.futures import ThreadPoolExecutor

    net, index = _index(seed=8)
    rng = np.random.default_rng(9)
    P = (rng.random((64, 200)) < 0.1).astype(np.float32)
    L = (rng.random((64, 30)) < 0.2).astype(np.float32)
    want = _brute(net, index.library, P, L).tolist()
    with ThreadPoolExecutor(max_workers=4) as pool:
        got = list(pool.map(lambda i: index.query(P[i], L[i]), range(64)))
    assert got == want
