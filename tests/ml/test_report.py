"""The report directory (ml/report.py): table, accuracy plot, t-SNE figures, JSON."""

from __future__ import annotations

import json

import numpy as np
import torch

from ml import report


def _result() -> dict:
    curve = [[t, min(1.0, t / 20)] for t in np.arange(0, 30.5, 0.5).tolist()]
    stat = {"mean": 0.5, "std": 0.05}
    return {
        "ground_truth": {"kind": "expert"},
        "folds": 5,
        "n_tasks": 10,
        "n_demos": 40,
        "models": {
            "chance": {
                "accuracy": {"mean": 0.112, "std": 0.01},
                "dtw_mt_per_instruction": {"mean": 27.8, "std": 0.6},
                "dtw_mt_per_manual": {"mean": 28.0, "std": 0.8},
                "curve": curve,
            },
            "ours": {
                "accuracy": stat,
                "dtw_mt_per_instruction": stat,
                "dtw_mt_per_manual": None,
                "curve": curve,
            },
            "part_classifier": {"skipped": "bundle lacks task_label"},
        },
    }


def test_table_rows_in_table_1_layout() -> None:
    md = report.table_markdown(_result())
    assert "| chance | 28.0 (± 0.8) | 27.8 (± 0.6) | 11.2 (± 1.0) |" in md
    assert "| ours | - | 0.5 (± 0.1) | 50.0 (± 5.0) |" in md
    assert "skipped: bundle lacks task_label" in md
    assert "5-fold" in md and "ground truth: expert" in md


def test_rows_pooled_over_fit_seeds_are_marked() -> None:
    """benchmarks/table1.py --fit-seeds: pooled rows get a star and the footnote names seeds."""
    result = _result()
    result["models"]["ours"]["fit_seeds"] = [0, 100, 200]
    md = report.table_markdown(result)
    assert "| ours * | - | 0.5 (± 0.1) | 50.0 (± 5.0) |" in md
    assert "| chance | 28.0" in md
    assert "fit seeds 0, 100, 200" in md and "3 x 5 (seed, fold)" in md
    assert "*" not in report.table_markdown(_result())


class _FakeEmbedding:
    """Stands in for ml.train.EmbeddingModel's embedding API (the report's only need)."""

    def __init__(self, bundle) -> None:
        torch.manual_seed(0)
        self.library = np.arange(bundle.n_demos)
        self._w = np.random.default_rng(0).normal(size=(bundle.P.shape[1], 5))

    def embed_tasks(self, bundle, tasks, layer="h3"):
        x = bundle.P[tasks] @ self._w
        return x if layer == "h3" else x[:, :3]

    def embed_demos(self, bundle, demos):
        return bundle.T[demos].reshape(len(demos), -1)[:, :5]


def test_report_files_are_written(tmp_path) -> None:
    from test_evaluate import make_bundle

    bundle = make_bundle()
    files = report.write_report(
        _result(),
        tmp_path,
        bundle=bundle,
        embedding_model=_FakeEmbedding(bundle),
        train_tasks=np.arange(bundle.n_tasks),
    )
    names = {f.name for f in files}
    assert names == {
        "table1.md",
        "accuracy_threshold.png",
        "evaluation.json",
        "tsne_h3.png",
        "tsne_h2pl.png",
    }
    for f in files:
        assert f.stat().st_size > 0
    assert (tmp_path / "accuracy_threshold.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert json.loads((tmp_path / "evaluation.json").read_text())["folds"] == 5


def test_report_without_an_embedding_model_has_no_tsne(tmp_path) -> None:
    files = report.write_report(_result(), tmp_path)
    assert {f.name for f in files} == {"table1.md", "accuracy_threshold.png", "evaluation.json"}
