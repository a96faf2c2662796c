"""Table 1 on the paper-sized synthetic benchmark: 5-fold CV of every model, JSON + report.

    .venv/bin/python benchmarks/table1.py --report out/table1 [--models all] [--seed 0]

Generates ``ml.synthetic.paper_sized(seed)`` (about 116 objects, 249 parts, 250 instructions,
1,225 crowd demonstrations, a third noisy, and one expert demonstration per instruction),
builds its feature bundle, cross-validates the models by object fold (ml/evaluate.py) and
prints the evaluation JSON (plus wall time and the machine's load average) on stdout; the
report directory gets Table 1, the accuracy-threshold plot and the t-SNE figures. ``--bundle``
caches the bundle (.npz) and ``--distances`` its all-pairs DTW-MT (.npy, spot-checked against
``ml.dtw`` when loaded) between runs. Timings depend on the machine; the load average is
printed with them.

``--fit-seeds N`` repeats the cross-validation with N fit seeds (0, 100, 200, ...) on the same
folds and pools them: each row's mean and standard deviation are then over the N x k (seed, fold)
results, its curve the mean of the seeds' curves, and ``fit_seeds`` lists the seeds. One seed's
table ranks close rows by chance (two rows 1-2 points apart swap between seeds); pooling says
which differences hold.

Rows can be run in separate processes (``--models a,b``, each printing its JSON) and merged:

    .venv/bin/python benchmarks/table1.py --merge r1.json r2.json --report out/table1 \
        --tsne-from out/ours_report

which orders the rows as Table 1, writes the report and copies the t-SNE figures of a run
that fitted ``ours`` with ``--report``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import sys
import time
from contextlib import nullcontext
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ml import evaluate, report  # noqa: E402
from ml.baselines import select  # noqa: E402
from ml.bundle import bundle_from_dataset, load_bundle, save_bundle  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--models", default="all")
    ap.add_argument("--folds", type=int, default=5)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--report", type=Path, default=None)
    ap.add_argument("--bundle", type=Path, default=None, help="cache of the feature bundle")
    ap.add_argument("--keep-going", action="store_true")
    ap.add_argument("--fit-seeds", type=int, default=1, help="fit seeds pooled per row")
    ap.add_argument(
        "--distances", type=Path, default=None, help="cache (.npy) of the all-pairs DTW-MT"
    )
    ap.add_argument(
        "--threads", type=int, default=None, help="torch and BLAS threads (default: library's)"
    )
    ap.add_argument("--merge", type=Path, nargs="+", default=None, help="JSONs to merge")
    ap.add_argument("--tsne-from", type=Path, default=None, help="report dir with t-SNE PNGs")
    args = ap.parse_args()
    if args.merge:
        merge(args.merge, args.report, args.tsne_from)
        return

    started = time.perf_counter()
    bundle = paper_bundle(args.seed, args.bundle)
    if args.distances is not None:
        cached_distances(bundle, args.distances)
    prepared = time.perf_counter()
    limit = evaluate.fit_threads(bundle, args.threads) if args.threads else nullcontext()
    runs = []
    with limit:
        for k in range(args.fit_seeds):
            runs.append(
                evaluate.cross_validate(
                    bundle,
                    select(args.models),
                    folds=args.folds,
                    seed=args.seed + 100 * k,
                    keep_fold_models=("ours",) if args.report and k == 0 else (),
                    keep_going=args.keep_going,
                )
            )
    ev = runs[0]
    done = time.perf_counter()
    out = pool_seeds([r.to_json() for r in runs])
    out["benchmark"] = {
        "dataset": f"ml.synthetic.paper_sized(seed={args.seed})",
        "prepare_s": round(prepared - started, 1),
        "evaluate_s": round(done - prepared, 1),
        "load_average": list(os.getloadavg()),
        "cpus": os.cpu_count(),
        "threads": args.threads,
        "machine": platform.processor() or platform.machine(),
    }
    if args.report is not None:
        report.write_report(
            out,
            args.report,
            bundle=bundle,
            embedding_model=ev.fold_models.get("ours"),
            train_tasks=ev.splits[0].train_tasks,
        )
    print(json.dumps(out, indent=2))


def paper_bundle(seed: int, cache: Path | None):
    """The feature bundle of ``ml.synthetic.paper_sized(seed)``: loaded from ``cache`` when it
    exists, else built (and written to ``cache`` when one is named)."""
    if cache is not None and cache.exists():
        return load_bundle(cache)
    from ml.synthetic import paper_sized

    bundle = bundle_from_dataset(paper_sized(seed=seed))
    if cache is not None:
        save_bundle(bundle, cache)
    return bundle


def pool_seeds(results: list[dict]) -> dict:
    """One evaluation JSON from runs that differ only in their fit seed (same folds).

    A row's accuracy and DTW-MT become mean and std over every (seed, fold) result, its curve
    the mean of the runs' curves; ``fit_seeds`` lists the seeds. Skipped or failed rows are
    taken from the first run."""
    import numpy as np

    from ml.metrics import mean_std

    out = dict(results[0])
    out["fit_seeds"] = [r["seed"] for r in results]
    models = {}
    for name, first in results[0]["models"].items():
        if "accuracy" not in first:
            models[name] = first
            continue
        rows = [r["models"][name] for r in results]
        folds = [
            dict(f, seed=r["seed"])
            for r, row in zip(results, rows, strict=True)
            for f in row["per_fold"]
        ]
        manual = first["dtw_mt_per_manual"] is not None
        curves = np.array([[a for _, a in row["curve"]] for row in rows]).mean(axis=0)
        models[name] = {
            "accuracy": mean_std([f["accuracy"] for f in folds]),
            "dtw_mt_per_instruction": mean_std([f["dtw_mt_per_instruction"] for f in folds]),
            "dtw_mt_per_manual": (
                mean_std([f["dtw_mt_per_manual"] for f in folds]) if manual else None
            ),
            "curve": [[t, float(a)] for (t, _), a in zip(first["curve"], curves, strict=True)],
            "per_seed_accuracy": [row["accuracy"]["mean"] for row in rows],
            "fit_seeds": out["fit_seeds"],
            "per_fold": folds,
            "seconds": sum(row.get("seconds", 0) for row in rows),
        }
    out["models"] = models
    return out


def cached_distances(bundle, path: Path, *, checks: int = 64) -> None:
    """Load (or compute and save) the bundle's all-pairs DTW-MT; spot-check a loaded cache.

    A cache is only trusted when ``checks`` random entries equal ``ml.dtw.dtw_mt`` of the
    bundle's scoring trajectories now (so a stale cache from other data or code is refused).
    """
    import numpy as np

    from ml.dtw import dtw_mt

    if not path.exists():
        np.save(path, bundle.demo_distances())
        return
    D = np.load(path, allow_pickle=False)
    if D.shape != (bundle.n_demos, bundle.n_demos):
        raise SystemExit(f"{path}: shape {D.shape} does not match {bundle.n_demos} demos")
    rng = np.random.default_rng(0)
    for i, j in rng.integers(0, bundle.n_demos, size=(checks, 2)):
        want = dtw_mt(bundle.dense(int(i)), bundle.dense(int(j))) if i != j else 0.0
        if abs(float(D[i, j]) - want) > 1e-3 * max(1.0, want):
            raise SystemExit(f"{path}: stale cache (entry {i},{j}: {D[i, j]} != {want})")
    bundle._cache["demo_dtw"] = D.astype(np.float32)


def merge(paths: list[Path], report_dir: Path | None, tsne_from: Path | None) -> None:
    """Merge evaluation JSONs of the same bundle and folds; rows in Table 1 order."""
    from ml.baselines import TABLE_ORDER

    parts = [json.loads(p.read_text()) for p in paths]
    base = dict(parts[0])
    for other in parts[1:]:
        for key in ("folds", "n_tasks", "n_demos", "seed"):
            if other[key] != base[key]:
                raise SystemExit(f"cannot merge: {key} differs ({other[key]} vs {base[key]})")
    rows = {k: v for part in parts for k, v in part["models"].items()}
    order = [n for n in TABLE_ORDER if n in rows] + [n for n in rows if n not in TABLE_ORDER]
    base["models"] = {n: rows[n] for n in order}
    base.pop("fit_seeds", None)  # pooled rows carry their own ``fit_seeds``
    base["benchmark"] = {
        "merged_from": [p.name for p in paths],
        "runs": [part.get("benchmark") for part in parts],
    }
    if report_dir is not None:
        report.write_report(base, report_dir)
        if tsne_from is not None:
            for png in sorted(tsne_from.glob("tsne_*.png")):
                shutil.copy2(png, Path(report_dir) / png.name)
    print(json.dumps(base, indent=2))


if __name__ == "__main__":
    main()
