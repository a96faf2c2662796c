"""Benchmark: DTW-MT pairwise (ml.dtw) against dtaidistance's C DTW on the same trajectories.

    .venv/bin/python benchmarks/dtw.py            # N=1000, m=50, plus the 10,000 runs
    .venv/bin/python benchmarks/dtw.py --quick    # N=1000, m=50 only

Prints one JSON object. With ``--repeat k`` the two N x N runs alternate k times and the best
wall time of each is kept (fairer on a loaded machine); "cells_per_cpu_s" divides by the
process CPU seconds of all threads instead, a figure that other agents' load disturbs less.
Both libraries compute each unordered pair once; "cells" counts the DP cells of those pairs,
N (N - 1) / 2 * m^2. dtaidistance runs
``dtw_ndim.distance_matrix_fast`` (OpenMP C, plain 7-D DTW: squared-Euclidean local cost,
square root of the total, its default) on the same trajectories without the gripper column;
DTW-MT runs the full metric (gripper, weights, rotation angle, path-length normalisation).
Numba is compiled (and its disk cache warmed) before timing.

The 10,000-trajectory figures use the paper's normalised length m = 15 ("Data
Pre-processing"; measured in full, float32 output) and the dense smoothed length m = 50 (the
synthetic demonstrations smoothed at 1 cm / 5 degrees have a median of 34 and a 90th
percentile of 54 waypoints; timed on a 1,000 x 10,000 block of rows and scaled to the
triangle, marked "extrapolated"). The machine may be shared: the 1-minute load average
before and after is reported.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import numba
import numpy as np

try:
    from dtaidistance import dtw_ndim
except ImportError:  # the peer is an optional extra, not a dependency of the product
    raise SystemExit(
        "benchmarks/dtw.py needs the bench extra: .venv/bin/pip install -e '.[bench]'"
    ) from None

from ml import dtw


def random_trajectories(n: int, m: int, seed: int) -> list[np.ndarray]:
    """Smooth-ish random trajectories ``(m, 8)``: 1 cm steps near the part, slow rotation,
    gripper states in a few runs."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        g = np.sort(rng.integers(0, 3, m))
        t = rng.normal(0, 0.1, 3) + np.cumsum(rng.normal(0, 0.006, (m, 3)), axis=0)
        q = rng.normal(size=4) + np.cumsum(rng.normal(0, 0.05, (m, 4)), axis=0)
        q /= np.linalg.norm(q, axis=1, keepdims=True)
        out.append(np.column_stack([g, t, q]))
    return out


CPU_S: list[float] = []  # process CPU seconds of each timed() call, in order


def timed(fn, *args, **kwargs) -> tuple[float, object]:
    """Wall seconds and result of one call; its CPU seconds (all threads) go to CPU_S."""
    cpu = time.process_time()
    start = time.perf_counter()
    result = fn(*args, **kwargs)
    wall = time.perf_counter() - start
    CPU_S.append(time.process_time() - cpu)
    return wall, result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=1000)
    parser.add_argument("--m", type=int, default=50)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--quick", action="store_true", help="skip the 10,000 runs")
    parser.add_argument(
        "--repeat", type=int, default=1, help="alternate the two N x N runs this often; best wall"
    )
    args = parser.parse_args()

    load_before = os.getloadavg()
    trajs = random_trajectories(args.n, args.m, args.seed)
    plain = [np.ascontiguousarray(t[:, 1:8]) for t in trajs]
    cells = args.n * (args.n - 1) / 2 * args.m**2

    dtw.pairwise(trajs[:8])  # compile / load the numba cache
    dtw.pairwise(trajs[:4], trajs[:3])
    dtw_ndim.distance_matrix_fast(plain[:8], 7)

    walls_ours, walls_peer, cpu_ours, cpu_peer = [], [], [], []
    for _ in range(max(1, args.repeat)):  # alternate, so both see the same machine load
        t, ours = timed(dtw.pairwise, trajs)
        walls_ours.append(t)
        cpu_ours.append(CPU_S[-1])
        t, peer = timed(dtw_ndim.distance_matrix_fast, plain, 7)
        walls_peer.append(t)
        cpu_peer.append(CPU_S[-1])
    assert np.all(np.isfinite(ours)) and np.all(np.isfinite(peer))  # type: ignore[call-overload]
    t_ours, t_peer = min(walls_ours), min(walls_peer)

    report: dict[str, object] = {
        "N": args.n,
        "m": args.m,
        "threads": numba.get_num_threads(),
        "cpu_count": os.cpu_count(),
        "cpu": platform.processor() or platform.machine(),
        "cells": cells,
        "repeat": max(1, args.repeat),
        "dtw_mt": {
            "wall_s": round(t_ours, 3),
            "walls_s": [round(t, 3) for t in walls_ours],
            "cells_per_s": round(cells / t_ours),
            "cells_per_cpu_s": round(cells / min(cpu_ours)),
        },
        "dtaidistance": {
            "function": "dtw_ndim.distance_matrix_fast (7-D, inner_dist='squared euclidean')",
            "wall_s": round(t_peer, 3),
            "walls_s": [round(t, 3) for t in walls_peer],
            "cells_per_s": round(cells / t_peer),
            "cells_per_cpu_s": round(cells / min(cpu_peer)),
        },
        "ratio_cpu_dtw_mt_over_dtaidistance": round(min(cpu_peer) / min(cpu_ours), 3),
        "ratio_dtw_mt_over_dtaidistance": round(t_peer / t_ours, 3),
    }

    if not args.quick:
        big = random_trajectories(10_000, 15, args.seed + 1)
        t15, _ = timed(dtw.pairwise, big, dtype=np.float32)
        n10 = len(big)
        cells15 = n10 * (n10 - 1) / 2 * 15**2
        dense = random_trajectories(10_000, 50, args.seed + 2)
        t50, _ = timed(dtw.pairwise, dense[:1000], dense, dtype=np.float32)
        block_cells = 1000 * n10 * 50**2
        tri_cells = n10 * (n10 - 1) / 2 * 50**2
        report["pairwise_10000"] = {
            "m15": {"wall_s": round(t15, 2), "cells_per_s": round(cells15 / t15)},
            "m50_extrapolated": {
                "block": "1000 x 10000",
                "block_wall_s": round(t50, 2),
                "wall_s": round(t50 * tri_cells / block_cells, 1),
                "cells_per_s": round(block_cells / t50),
            },
        }
    report["loadavg_1min_before_after"] = [round(load_before[0], 2), round(os.getloadavg()[0], 2)]
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
