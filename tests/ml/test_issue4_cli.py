"""Issue 4, "Bad input" and items 6-7 through the command line (in-process, real files).

* a bundle with mismatched lengths, NaN, an empty vocabulary or a fold with no task to score
  makes ``robobarista evaluate`` / ``train`` exit 2 with one line naming the file, before any
  model is fitted (a model whose ``fit`` raises proves that no training started);
* a model needing what the bundle lacks (``ours_experts`` without experts, ``part_classifier``
  without part labels) is a skipped row with its reason while the other rows run;
* ``--report`` writes Table 1, the accuracy-threshold plot and the two t-SNE figures.

The embedding variants are swapped for quick ones (tests/ml/test_train.py ``quick``) so that a
whole cross-validation takes about a second.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner

import ml.baselines
import ml.train
from app.cli import cli
from ml.bundle import Bundle, save_bundle
from ml.train import EmbeddingModel
from tests.ml.test_train import quick, tiny_bundle


def _invoke(*args: str) -> Any:
    return CliRunner().invoke(cli, list(args))


def _stderr(result: Any) -> str:
    try:
        return str(result.stderr)
    except ValueError:  # click < 8.2 mixes the streams
        return str(result.output)


class NeverFit:
    """A model that must never be fitted: a bad bundle fails before any training starts."""

    name = "never_fit"
    requires: frozenset[str] = frozenset()

    def fit(self, bundle: Any, train_tasks: np.ndarray, *, seed: int) -> None:
        raise AssertionError("training started on a bad bundle")

    def predict(self, bundle: Any, test_tasks: np.ndarray) -> np.ndarray:
        raise AssertionError("unreachable")


@pytest.fixture
def never_fit(monkeypatch: pytest.MonkeyPatch) -> str:
    monkeypatch.setitem(ml.baselines.BASELINES, "never_fit", NeverFit)
    return "never_fit"


@pytest.fixture
def quick_variants(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every embedding row of Table 1 with the tiny training budget of the stage tests."""
    for name, make in list(ml.train.VARIANTS.items()):
        cfg = make().config

        def factory(name: str = name, cfg: Any = cfg) -> EmbeddingModel:
            return EmbeddingModel(
                quick(
                    pretrain=cfg.pretrain,
                    noise_handling=cfg.noise_handling,
                    loss_augmented=cfg.loss_augmented,
                    train_sources=cfg.train_sources,
                ),
                name=name,
            )

        monkeypatch.setitem(ml.train.VARIANTS, name, factory)


def _good_arrays() -> dict[str, np.ndarray]:
    b = tiny_bundle()
    return {k: b.arrays()[k] for k in ("P", "L", "T", "demo_task", "task_fold")}


def _bad(kind: str) -> dict[str, np.ndarray]:
    a = _good_arrays()
    if kind == "mismatched lengths":
        a["L"] = a["L"][:-1]
    elif kind == "NaN":
        a["P"] = a["P"].copy()
        a["P"][3, 7] = np.nan
    elif kind == "empty vocabulary":
        a["L"] = np.zeros((len(a["P"]), 0), np.float32)
    elif kind == "no word in any instruction":  # columns, but every row zero
        a["L"] = np.zeros_like(a["L"])
    elif kind == "demo_task too short":
        a["demo_task"] = a["demo_task"][:-2]
    return a


BAD = {
    "mismatched lengths": "L has 14 rows but P has 15",
    "NaN": "P has NaN or infinite values",
    "empty vocabulary": "empty vocabulary",
    "no word in any instruction": "fold 0: empty vocabulary",
    "demo_task too short": "demo_task has length",
}


@pytest.mark.parametrize("kind", list(BAD))
def test_evaluate_refuses_a_bad_bundle_naming_the_file(
    kind: str, tmp_path: Path, never_fit: str
) -> None:
    path = tmp_path / f"{kind.replace(' ', '_')}.npz"
    np.savez(path, **_bad(kind))  # written by hand, as features computed elsewhere would be
    out = tmp_path / "eval.json"
    res = _invoke(
        "evaluate", "--features", str(path), "--folds", "3", "--models", never_fit,
        "--json", str(out),
    )  # fmt: skip
    assert res.exit_code == 2, res.output
    err = _stderr(res)
    assert str(path) in err and BAD[kind] in err
    assert len(err.strip().splitlines()) == 1  # one clear line, no traceback
    assert not out.exists()


@pytest.mark.parametrize("kind", ["mismatched lengths", "NaN"])
def test_train_refuses_a_bad_bundle_naming_the_file(kind: str, tmp_path: Path) -> None:
    path = tmp_path / "bad.npz"
    np.savez(path, **_bad(kind))
    res = _invoke("train", "--features", str(path), "--out", str(tmp_path / "ckpt"), "--quiet")
    assert res.exit_code == 2
    assert f"{path}: {BAD[kind]}" in _stderr(res)
    assert not (tmp_path / "ckpt").exists()


def test_a_fold_with_no_task_to_score_fails_before_training(tmp_path: Path, never_fit: str) -> None:
    b = tiny_bundle()
    empty = np.flatnonzero(b.task_fold == 1)  # fold 1 loses every demonstration
    keep = ~np.isin(b.demo_task, empty)
    path = tmp_path / "fold1_empty.npz"
    save_bundle(b.select_demos(keep), path)
    res = _invoke("evaluate", "--features", str(path), "--folds", "3", "--models", never_fit)
    assert res.exit_code == 2, res.output
    err = _stderr(res)
    assert str(path) in err and "fold 1" in err and "no task to score" in err


def test_evaluate_from_a_dataset_with_only_stop_words_fails_clearly(tmp_path: Path) -> None:
    from ml.dataset import write_dataset
    from ml.synthetic import generate

    ds = generate(3, seed=2, points_per_part=100, scene_points=300)
    for ins in ds.instructions:
        ins.text = "Put it on the top of that"  # every word a stop word
    root = tmp_path / "stopwords"
    write_dataset(ds, root)
    res = _invoke("evaluate", "--dataset", str(root), "--models", "chance", "--folds", "2")
    assert res.exit_code == 2, res.output
    err = _stderr(res)
    assert str(root) in err and "empty vocabulary" in err


def _bundle_without_experts_and_labels(tmp_path: Path) -> Path:
    b = tiny_bundle(experts=False)
    assert b.task_label is None and not b.has("experts")
    path = tmp_path / "crowd_only.npz"
    save_bundle(b, path)
    return path


def test_rows_needing_what_the_bundle_lacks_are_skipped_and_the_rest_run(
    tmp_path: Path, quick_variants: None
) -> None:
    path = _bundle_without_experts_and_labels(tmp_path)
    out, rep = tmp_path / "eval.json", tmp_path / "report"
    res = _invoke(
        "evaluate", "--features", str(path), "--folds", "3",
        "--models", "chance,part_classifier,ours_experts,ours",
        "--json", str(out), "--report", str(rep),
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    rows = json.loads(out.read_text())["models"]
    assert list(rows) == ["chance", "part_classifier", "ours_experts", "ours"]
    assert "task_label" in rows["part_classifier"]["skipped"]
    assert "expert" in rows["ours_experts"]["skipped"]
    for name in ("chance", "ours"):
        assert 0.0 <= rows[name]["accuracy"]["mean"] <= 1.0
        assert rows[name]["dtw_mt_per_manual"] is None  # the bundle has no task_manual
    table = (rep / "table1.md").read_text()
    assert "| part_classifier | skipped: bundle lacks task_label |" in table
    assert "| ours_experts | skipped:" in table and "| ours | " in table
    for png in ("accuracy_threshold.png", "tsne_h3.png", "tsne_h2pl.png"):
        assert (rep / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", png
    assert json.loads((rep / "evaluation.json").read_text())["models"].keys() == rows.keys()


def test_report_t_sne_comes_from_any_embedding_row_when_ours_is_not_run(
    tmp_path: Path, quick_variants: None
) -> None:
    path = _bundle_without_experts_and_labels(tmp_path)
    rep = tmp_path / "report"
    res = _invoke(
        "evaluate", "--features", str(path), "--folds", "3", "--models", "chance,lmnn",
        "--report", str(rep),
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    assert (rep / "tsne_h3.png").is_file() and (rep / "tsne_h2pl.png").is_file()
    res = _invoke(
        "evaluate", "--features", str(path), "--folds", "3", "--models", "chance",
        "--report", str(tmp_path / "r2"),
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    assert not (tmp_path / "r2" / "tsne_h3.png").exists()
    assert "no t-SNE figures" in _stderr(res)


def test_any_np_and_nl_from_elsewhere_evaluate_and_train(
    tmp_path: Path, quick_variants: None
) -> None:
    # 60 point-cloud and 9 language features: not our 2,000 occupancy cells nor a vocabulary
    b = tiny_bundle()
    assert b.P.shape[1] == 60 and b.L.shape[1] == 9
    path = tmp_path / "elsewhere.npz"
    np.savez(path, **{k: v for k, v in b.arrays().items()})
    res = _invoke(
        "evaluate", "--features", str(path), "--folds", "3", "--models", "tasksim_weights,ours",
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    rows = json.loads(res.stdout)["models"]
    assert all("accuracy" in rows[n] for n in ("tasksim_weights", "ours"))
    quick_set = [
        "--set", "sda_epochs=2", "--set", "pretrain_epochs=2", "--set", "pretrain_tau_epochs=2",
        "--set", "finetune_epochs=3", "--set", "thresholds=[[5.0, 10.0]]",
    ]  # fmt: skip
    res = _invoke("train", "--features", str(path), "--out", str(tmp_path / "ck"), "--quiet",
                  *quick_set)  # fmt: skip
    assert res.exit_code == 0, res.output
    meta = json.loads((tmp_path / "ck" / "meta.json").read_text())
    assert (meta["feature_spec"]["n_p"], meta["feature_spec"]["n_l"]) == (60, 9)
    assert (meta["net"]["n_p"], meta["net"]["n_l"]) == (60, 9)


def test_bundle_type_is_what_the_cli_loads(tmp_path: Path) -> None:
    """The hand-written .npz of these tests is a valid bundle (guards the fixtures)."""
    from ml.bundle import load_bundle

    path = tmp_path / "ok.npz"
    np.savez(path, **_good_arrays())
    assert isinstance(load_bundle(path), Bundle)


class Broken(NeverFit):
    """Fails inside its fit on a good bundle: a model failure, not bad input."""

    name = "broken"

    def fit(self, bundle: Any, train_tasks: np.ndarray, *, seed: int) -> None:
        raise ValueError("kaput")


def test_a_model_failing_on_good_input_is_not_called_bad_input(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(ml.baselines.BASELINES, "broken", Broken)
    path = tmp_path / "good.npz"
    save_bundle(tiny_bundle(), path)
    res = _invoke("evaluate", "--features", str(path), "--folds", "3", "--models", "broken")
    assert res.exit_code == 1, res.output
    assert "model 'broken' failed: ValueError: kaput" in _stderr(res)
    out = tmp_path / "eval.json"
    res = _invoke(
        "evaluate", "--features", str(path), "--folds", "3", "--models", "broken,chance",
        "--keep-going", "--json", str(out),
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    rows = json.loads(out.read_text())["models"]
    assert rows["broken"] == {"error": "ValueError: kaput"} and "accuracy" in rows["chance"]
