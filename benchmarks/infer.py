"""Per-query inference time: ``ours`` (embed + nearest neighbour) against the ISRR baseline.

    .venv/bin/python benchmarks/infer.py [--bundle cache.npz --distances cache.npy] [--queries N]

Paper, "Does embedding improve efficiency?": with a library of 962 trajectories (first test
fold), our model embeds the (point cloud, instruction) pair once and takes the maximum dot
product over pre-embedded trajectories (0.0135 ms per query on a GPU), while the deep
multimodal network without embedding must score every (p, l, tau) triple (2.3206 ms), 171x.

Here both models are fitted on fold 0's training tasks of the paper-sized synthetic bundle and
timed on CPU with one thread, over ``--queries`` queries cycling through fold 0's test tasks.

**One library for both.** Fold 0's training tasks hold 982 crowd demonstrations (the
baseline's library); ``ours`` would normally search only its trusted ones (about 720). Both
models here search the same ``LIBRARY`` = 962 demonstrations, as in the paper: a seeded sample
of those 982 (all of them if there are fewer). ``ours`` gets them embedded by its trajectory
tower, the baseline scores them; each is first checked to return exactly what its model's
``predict`` returns over that library, on every test task.

* ``ours.single_ms``: ``ml.index.EmbeddingIndex.query_sparse`` (one numba call per query);
  ``ours.batch_ms``: ``query_batch`` of all queries at once, divided by their number.
* ``deep_multimodal_no_embedding.single_ms``: one query scored against every library
  trajectory with the trajectory half of its h2 pre-activation cached (the cheapest exact way to
  run that network; numpy float32, BLAS); ``.batch_ms`` the same for 16 queries at once;
  ``.uncached_single_ms`` re-runs the trajectory layers for every query, as a network that
  consumes each (p, l, tau) triple whole does.
* ``multiply_adds``: per query, as each computation runs (``ours``: the rows actually summed,
  i.e. the occupied voxels, present words and ReLU-positive units, averaged over the test
  tasks; the baseline: its dense query half plus, for every trajectory, h2 -> h3 -> score).
  Their ratio bounds what the time ratio can be unless ``ours`` runs faster per multiply-add
  than a BLAS sgemm.

``ratio`` = baseline single / ours single (the headline), ``ratio_batch`` likewise. The JSON
carries the load average, since the machine may be shared.
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np
import torch
from threadpoolctl import threadpool_limits

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from ml.baselines.deep import DeepScoringModel  # noqa: E402
from ml.baselines.library import demos_of  # noqa: E402
from ml.features import trajectory_vectors_from_fixed  # noqa: E402
from ml.index import EmbeddingIndex, warm_up  # noqa: E402
from ml.train import VARIANTS  # noqa: E402

LIBRARY = 962  # the paper's library size (first test fold)


def _relu(x: np.ndarray) -> np.ndarray:
    return np.maximum(x, 0.0, out=x)


class BaselineScorer:
    """The fitted MultimodalScorer as float32 numpy arrays; exact same function."""

    def __init__(self, model: DeepScoringModel, bundle) -> None:
        net = model.net
        assert net is not None and model._lib is not None
        sd = {k: v.detach().cpu().numpy().astype(np.float32) for k, v in net.state_dict().items()}
        self.w1p, self.b1p = sd["h1_p.weight"].T.copy(), sd["h1_p.bias"]
        self.w1l, self.b1l = sd["h1_l.weight"].T.copy(), sd["h1_l.bias"]
        self.w1t, self.b1t = sd["h1_tau.weight"].T.copy(), sd["h1_tau.bias"]
        self.w2x, self.b2x = sd["h2_x.weight"].T.copy(), sd["h2_x.bias"]
        self.w2t = sd["h2_tau.weight"].T.copy()
        self.w3, self.b3 = sd["rest.1.weight"].T.copy(), sd["rest.1.bias"]
        self.w4, self.b4 = sd["rest.3.weight"].T.copy(), sd["rest.3.bias"]
        x = trajectory_vectors_from_fixed(np.asarray(bundle.T)[model._lib])
        self.tau = ((x - model._mean) * model._scale).astype(np.float32)
        self.lib_half = self.traj_half()

    def traj_half(self) -> np.ndarray:
        return _relu(self.tau @ self.w1t + self.b1t) @ self.w2t  # (K, h2)

    def query_half(self, p: np.ndarray, lang: np.ndarray) -> np.ndarray:
        h = np.concatenate([_relu(p @ self.w1p + self.b1p), _relu(lang @ self.w1l + self.b1l)], -1)
        return h @ self.w2x + self.b2x  # (B, h2)

    def best(self, q: np.ndarray, lib_half: np.ndarray) -> np.ndarray:
        z = _relu(q[:, None, :] + lib_half[None, :, :])  # (B, K, h2)
        h3 = _relu(z @ self.w3 + self.b3)
        return np.argmax((h3 @ self.w4)[..., 0] + self.b4[0], axis=1)


def _macs_ours(index: EmbeddingIndex, p: np.ndarray, lang: np.ndarray) -> int:
    """Multiply-adds of one sparse query as ``query_sparse`` runs it (rows actually summed)."""
    h1p = _relu(p @ index.w1p + index.b1p)
    h1l = _relu(lang @ index.w1l + index.b1l)
    h2 = _relu(h1p @ index.w2p.T + h1l @ index.w2l.T + index.b2p)
    h3 = _relu(h2 @ index.w3.T + index.b3)
    n1p, n1l, n2, m = index.w1p.shape[1], index.w1l.shape[1], len(index.w2p), len(index.w3)
    return int(
        np.count_nonzero(p) * n1p
        + np.count_nonzero(lang) * n1l
        + (np.count_nonzero(h1p) + np.count_nonzero(h1l)) * n2
        + np.count_nonzero(h2) * m
        + np.count_nonzero(h3) * len(index)
    )


def _macs_base(s: BaselineScorer) -> int:
    """Multiply-adds of one cached baseline query: dense query half, then per trajectory."""
    query = s.w1p.size + s.w1l.size + s.w2x.size
    per_traj = s.w3.size + s.w4.size
    return int(query + len(s.lib_half) * per_traj)


def _time(fn, n: int) -> float:
    t0 = time.perf_counter()
    for i in range(n):
        fn(i)
    return (time.perf_counter() - t0) / n * 1000.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bundle", type=Path, default=None, help="cache of the feature bundle")
    ap.add_argument("--distances", type=Path, default=None, help="all-pairs DTW-MT cache")
    ap.add_argument("--queries", type=int, default=10000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    torch.set_num_threads(1)
    threadpool_limits(1)  # BLAS: one thread, both models

    from table1 import cached_distances, paper_bundle  # same directory

    bundle = paper_bundle(args.seed, args.bundle)
    if args.distances is not None:
        cached_distances(bundle, args.distances)
    train = np.flatnonzero(
        (bundle.task_fold != 0) & np.isin(np.arange(bundle.n_tasks), bundle.demo_task)
    )
    test = np.flatnonzero(bundle.task_fold == 0)

    t0 = time.perf_counter()
    ours = VARIANTS["ours"]()
    ours.fit(bundle, train, seed=args.seed)
    fit_ours = time.perf_counter() - t0
    t0 = time.perf_counter()
    base = DeepScoringModel(multimodal=True, noise_handling=False)
    base.fit(bundle, train, seed=args.seed)
    fit_base = time.perf_counter() - t0

    pool = demos_of(bundle, train)
    assert np.array_equal(pool, base._lib)  # what the baseline scores after fit
    lib = pool
    if len(pool) > LIBRARY:
        lib = np.sort(np.random.default_rng(args.seed).choice(pool, LIBRARY, replace=False))
    ours = copy.copy(ours)  # the fitted model, searching ``lib`` instead of its trusted library
    ours.library, ours.library_emb = lib, ours.embed_demos(bundle, lib)
    base = copy.copy(base)
    base._lib = lib

    index = EmbeddingIndex.from_net(ours.net, ours.library_emb)
    warm_up(index)
    P = bundle.P[test].astype(np.float32)
    L = bundle.L[test].astype(np.float32)
    sparse = [
        (np.flatnonzero(p).astype(np.int64), np.flatnonzero(lg).astype(np.int64))
        for p, lg in zip(P, L, strict=True)
    ]
    n, nq = args.queries, len(test)
    # exactness checks before timing, on every test task
    got = ours.library[[index.query_sparse(*sparse[i]) for i in range(nq)]]
    assert np.array_equal(got, ours.predict(bundle, test))
    scorer = BaselineScorer(base, bundle)
    check = base._lib[scorer.best(scorer.query_half(P, L), scorer.lib_half)]
    assert np.array_equal(check, base.predict(bundle, test))

    ours_single = _time(lambda i: index.query_sparse(*sparse[i % nq]), n)
    reps = max(1, n // nq)
    Pb, Lb = np.tile(P, (reps, 1)), np.tile(L, (reps, 1))
    t0 = time.perf_counter()
    index.query_batch(Pb, Lb)
    ours_batch = (time.perf_counter() - t0) / len(Pb) * 1000.0

    n_base = max(50, n // 20)
    base_single = _time(
        lambda i: scorer.best(scorer.query_half(P[i % nq][None], L[i % nq][None]), scorer.lib_half),
        n_base,
    )
    base_uncached = _time(
        lambda i: scorer.best(
            scorer.query_half(P[i % nq][None], L[i % nq][None]), scorer.traj_half()
        ),
        n_base,
    )
    t0 = time.perf_counter()
    for a in range(0, nq * 4, 16):
        rows = np.arange(a, a + 16) % nq
        scorer.best(scorer.query_half(P[rows], L[rows]), scorer.lib_half)
    base_batch = (time.perf_counter() - t0) / (nq * 4) * 1000.0

    macs_ours = float(np.mean([_macs_ours(index, P[i : i + 1], L[i : i + 1]) for i in range(nq)]))
    macs_base = _macs_base(scorer)
    out = {
        "library_trajectories": int(len(index)),
        "baseline_library_trajectories": int(len(base._lib)),
        "library_pool": int(len(pool)),
        "test_tasks": int(nq),
        "queries": {"ours": n, "deep_multimodal_no_embedding": n_base},
        "ours": {"single_ms": ours_single, "batch_ms": ours_batch, "fit_s": round(fit_ours, 1)},
        "deep_multimodal_no_embedding": {
            "single_ms": base_single,
            "batch_ms": base_batch,
            "uncached_single_ms": base_uncached,
            "fit_s": round(fit_base, 1),
        },
        "ratio": base_single / ours_single,
        "ratio_batch": base_batch / ours_batch,
        "ratio_uncached": base_uncached / ours_single,
        "multiply_adds": {
            "ours": round(macs_ours),
            "deep_multimodal_no_embedding": macs_base,
            "ratio": macs_base / macs_ours,
        },
        "paper": {"ours_ms": 0.0135, "baseline_ms": 2.3206, "ratio": 171.9, "device": "GPU"},
        "target": {"ours_single_ms_max": 0.010, "ratio_min": 171},
        "threads": 1,
        "load_average": list(os.getloadavg()),
        "cpus": os.cpu_count(),
        "machine": platform.processor() or platform.machine(),
    }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
