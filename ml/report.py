"""The evaluation report directory: Table 1, the accuracy-threshold plot and t-SNE figures.

Files written by :func:`write_report` into ``out_dir``:

* ``table1.md``: the paper's Table 1 layout, one row per model in the order evaluated:
  per-manual DTW-MT, per-instruction DTW-MT and accuracy (%), each "mean (± std)" over folds;
  skipped rows say why, failed rows say what failed.
* ``accuracy_threshold.png``: accuracy against the DTW-MT threshold, 0 to 30 (paper Fig. 10).
* ``tsne_h3.png`` and ``tsne_h2pl.png`` (when a fitted embedding model of fold 0 is given): the
  training data of that fold projected to h3 (point-cloud/language pairs as inverted
  triangles, trajectories as circles; paper Fig. 11) and to h2,pl (paper Fig. 12), embedded in
  2-D with scikit-learn's t-SNE and coloured by the expert's part label (``task_label``) or,
  without labels, by a k-means motion cluster of the trajectories.
* ``evaluation.json``: the evaluation JSON itself.

Plotting uses matplotlib's Agg backend (no display).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

TSNE_SEED = 0


def _cell(stat: Mapping[str, float] | None, scale: float = 1.0) -> str:
    if stat is None:
        return "-"
    return f"{stat['mean'] * scale:.1f} (± {stat['std'] * scale:.1f})"


def table_markdown(result: Mapping[str, Any]) -> str:
    """Table 1 as GitHub markdown from the evaluation JSON."""
    gt = result.get("ground_truth", {})
    lines = [
        f"Results with {result['folds']}-fold cross-validation by object "
        f"({result['n_tasks']} tasks, {result['n_demos']} demonstrations; ground truth: "
        f"{gt.get('kind', '?')}). Mean (± std) over folds.",
        "",
        "| Model | per manual DTW-MT | per instruction DTW-MT | Accuracy (%) |",
        "|---|---|---|---|",
    ]
    pooled: list[int] | None = None
    for name, row in result["models"].items():
        seeds = row.get("fit_seeds") or [0]
        if len(seeds) > 1:  # benchmarks/table1.py --fit-seeds: std over seed x fold results
            pooled = seeds
            name = f"{name} *"
        if "skipped" in row:
            lines.append(f"| {name} | skipped: {row['skipped']} | | |")
        elif "error" in row:
            lines.append(f"| {name} | failed: {row['error']} | | |")
        else:
            lines.append(
                f"| {name} | {_cell(row['dtw_mt_per_manual'])} | "
                f"{_cell(row['dtw_mt_per_instruction'])} | {_cell(row['accuracy'], 100.0)} |"
            )
    if pooled is not None:
        lines += [
            "",
            f"\\* pooled over fit seeds {', '.join(map(str, pooled))} on the same folds: mean "
            f"(± std) over the {len(pooled)} x {result['folds']} (seed, fold) results.",
        ]
    return "\n".join(lines) + "\n"


def plot_curves(result: Mapping[str, Any], path: Path) -> None:
    """Accuracy (%) against the DTW-MT threshold for every evaluated model."""
    fig, ax = plt.subplots(figsize=(7, 5))
    cmap = plt.get_cmap("tab20")  # 16 rows: one colour each (the default cycle repeats at 10)
    for k, (name, row) in enumerate(result["models"].items()):
        if "curve" not in row:
            continue
        curve = np.asarray(row["curve"], dtype=np.float64)
        ours = name.startswith("ours")  # our model and its ablations solid, baselines dashed
        ax.plot(
            curve[:, 0],
            100 * curve[:, 1],
            label=name,
            color=cmap(k % 20),
            ls="-" if ours else "--",
            lw=2.5 if name == "ours" else 1.2,
        )
    ax.axvline(10.0, color="grey", ls=":", lw=1)
    ax.set_xlabel("DTW-MT threshold")
    ax.set_ylabel("accuracy (%)")
    ax.set_xlim(0, 30)
    ax.set_ylim(0, 100)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower right")
    ax.set_title("Accuracy versus DTW-MT threshold")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _colours(
    bundle: Any, tasks: np.ndarray, demos: np.ndarray
) -> tuple[np.ndarray, np.ndarray, str]:
    """Category of each task and demo: part label when known, else a motion cluster."""
    labels = getattr(bundle, "task_label", None)
    demo_task = np.asarray(bundle.demo_task)
    if labels is not None and np.any(np.asarray(labels)[tasks] != ""):
        labels = np.asarray(labels).astype(str)
        lab = np.where(labels == "", "unlabelled", labels)
        return lab[tasks], lab[demo_task[demos]], "part label"
    from sklearn.cluster import KMeans

    from ml.features import trajectory_vectors_from_fixed

    x = trajectory_vectors_from_fixed(np.asarray(bundle.T)[demos])
    k = int(min(6, len(demos)))
    cluster = KMeans(n_clusters=k, n_init=4, random_state=TSNE_SEED).fit_predict(x)
    names = np.array([f"motion {c}" for c in cluster])
    per_task: dict[int, str] = {}
    for d, c in zip(demos, names, strict=True):
        per_task.setdefault(int(demo_task[d]), c)
    task_names = np.array([per_task.get(int(t), "none") for t in tasks])
    return task_names, names, "motion cluster"


def _tsne(x: np.ndarray) -> np.ndarray:
    """(n, d) embeddings -> (n, 2) t-SNE coordinates (Barnes-Hut, seeded), on one thread.

    scikit-learn's Barnes-Hut gradient runs an OpenMP loop per iteration; on a small or busy
    machine the threads' synchronisation costs far more than the work (24 points took 20-40 s
    on 2 loaded cores, 0.05 s on one thread), so the projection is pinned to a single thread.
    """
    from sklearn.manifold import TSNE
    from threadpoolctl import threadpool_limits

    perplexity = float(max(2.0, min(30.0, (len(x) - 1) / 3.0)))
    with threadpool_limits(limits=1):
        out: np.ndarray = TSNE(
            n_components=2, perplexity=perplexity, init="pca", random_state=TSNE_SEED
        ).fit_transform(x)
    return out


def _scatter(path: Path, title: str, groups: list[tuple[np.ndarray, np.ndarray, str, str]]) -> None:
    """groups: (xy (n, 2), category (n,), marker, kind) drawn on one axis."""
    cats = sorted({c for _, cat, _, _ in groups for c in cat})
    cmap = plt.get_cmap("tab10" if len(cats) <= 10 else "tab20")
    colour = {c: cmap(i % cmap.N) for i, c in enumerate(cats)}
    fig, ax = plt.subplots(figsize=(8, 7))
    for xy, cat, marker, kind in groups:
        for c in cats:
            sel = cat == c
            if sel.any():
                ax.scatter(
                    xy[sel, 0],
                    xy[sel, 1],
                    s=22 if marker == "v" else 10,
                    marker=marker,
                    color=colour[c],
                    alpha=0.75,
                    linewidths=0,
                )
        ax.scatter([], [], marker=marker, color="k", label=kind)
    for c in cats:
        ax.scatter([], [], marker="s", color=colour[c], label=c)
    ax.legend(fontsize=7, loc="best", markerscale=1.2)
    ax.set_title(title)
    ax.set_xticks([])
    ax.set_yticks([])
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_embeddings(model: Any, bundle: Any, train_tasks: np.ndarray, out_dir: Path) -> list[Path]:
    """t-SNE figures of h3 and h2,pl of a fitted embedding model (fold 0's training data).

    Needs the model's ``embed_tasks(bundle, tasks, layer=...)`` and ``embed_demos(bundle,
    demos)`` (ml.train.EmbeddingModel); returns the files written (none for other models).
    """
    if not (hasattr(model, "embed_tasks") and hasattr(model, "embed_demos")):
        return []
    from ml.baselines.library import demos_of

    tasks = np.asarray(train_tasks, dtype=np.int64)
    library = np.asarray(getattr(model, "library", ()), dtype=np.int64)
    demos = library if len(library) else demos_of(bundle, tasks)
    task_cat, demo_cat, colour_by = _colours(bundle, tasks, demos)
    who = f"{model.name}: " if isinstance(getattr(model, "name", None), str) else ""
    written = []
    x_pl = np.asarray(model.embed_tasks(bundle, tasks))
    x_t = np.asarray(model.embed_demos(bundle, demos))
    xy = _tsne(np.concatenate([x_pl, x_t]))
    path = out_dir / "tsne_h3.png"
    _scatter(
        path,
        f"{who}h3 (t-SNE), coloured by {colour_by}",
        [
            (xy[: len(tasks)], task_cat, "v", "point-cloud/language"),
            (xy[len(tasks) :], demo_cat, "o", "trajectory"),
        ],
    )
    written.append(path)
    h2 = np.asarray(model.embed_tasks(bundle, tasks, layer="h2pl"))
    path = out_dir / "tsne_h2pl.png"
    _scatter(
        path,
        f"{who}h2,pl (t-SNE), coloured by {colour_by}",
        [(_tsne(h2), task_cat, "v", "point-cloud/language")],
    )
    written.append(path)
    return written


def write_report(
    result: Mapping[str, Any],
    out_dir: str | Path,
    *,
    bundle: Any = None,
    embedding_model: Any = None,
    train_tasks: np.ndarray | None = None,
) -> list[Path]:
    """Write the report files (module docstring) and return their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = [out / "table1.md", out / "accuracy_threshold.png", out / "evaluation.json"]
    files[0].write_text(table_markdown(result), encoding="utf-8")
    plot_curves(result, files[1])
    files[2].write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    if embedding_model is not None and bundle is not None and train_tasks is not None:
        files += plot_embeddings(embedding_model, bundle, train_tasks, out)
    return files
