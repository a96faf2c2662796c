"""Wall time and peak memory of ``robobarista train`` on the paper-sized synthetic dataset.

    .venv/bin/python benchmarks/train.py [--seed 0] [--work DIR] [--variant ours]

Generates ``ml.synthetic.paper_sized(seed)`` (116 objects, 249 parts, 250 instructions, 1,225
crowd demonstrations + experts) into a dataset directory once (not timed), then runs
``robobarista train --dataset DIR --out CKPT --quiet`` as a child process and prints one JSON
object: wall seconds, peak resident memory of the child (``getrusage(RUSAGE_CHILDREN)``), the
train command's own summary (counts, held-out DTW-MT, thresholds), the CPU count and the load
average before and after (the numbers mean little on a machine shared with other jobs).
Target (issue 4): at most 120 s on 2 cores.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--variant", default="ours")
    ap.add_argument("--work", type=Path, default=None, help="keep the dataset and checkpoint here")
    args = ap.parse_args()
    work = args.work or Path(tempfile.mkdtemp(prefix="robobarista-bench-train-"))
    data_dir = work / f"paper-s{args.seed}"
    if not (data_dir / "dataset.json").exists():
        from ml.dataset import write_dataset
        from ml.synthetic import paper_sized

        t0 = time.perf_counter()
        write_dataset(paper_sized(seed=args.seed), data_dir)
        gen_s = time.perf_counter() - t0
    else:
        gen_s = 0.0
    exe = Path(sys.executable).with_name("robobarista")
    cmd = [
        str(exe),
        "train",
        "--dataset",
        str(data_dir),
        "--out",
        str(work / "ckpt"),
        "--variant",
        args.variant,
        "--seed",
        str(args.seed),
        "--quiet",
    ]
    load_before = os.getloadavg()
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    load_after = os.getloadavg()
    if proc.returncode != 0:
        sys.stderr.write(proc.stderr)
        raise SystemExit(proc.returncode)
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    print(
        json.dumps(
            {
                "benchmark": "train",
                "command": " ".join(cmd),
                "wall_s": round(wall, 2),
                "cpu_s": round(usage.ru_utime + usage.ru_stime, 2),
                "peak_rss_mib": round(usage.ru_maxrss / 1024, 1),
                "target_s": 120,
                "dataset_generation_s": round(gen_s, 2),
                "train_summary": summary,
                "cpus": os.cpu_count(),
                "load_average_before": [round(x, 2) for x in load_before],
                "load_average_after": [round(x, 2) for x in load_after],
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
