"""``robobarista features export`` and ``robobarista train`` (app/cli/ml.py), in-process."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner

from app.cli import cli
from app.core.settings import get_settings
from ml.bundle import load_bundle
from ml.checkpoint import load_checkpoint
from ml.dataset import write_dataset


@pytest.fixture
def run(sqlite_db: Any) -> Callable[..., Any]:
    runner = CliRunner()
    env = {
        "ROBOBARISTA_DATABASE_URL": sqlite_db.url,
        "ROBOBARISTA_DATA_DIR": str(sqlite_db.tmp_path / "data"),
        "COLUMNS": "120",
    }

    def invoke(*args: str) -> Any:
        get_settings.cache_clear()
        return runner.invoke(cli, list(args), env=env, catch_exceptions=False)

    return invoke


@pytest.fixture(scope="module")
def dataset_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from ml.synthetic import generate

    root = tmp_path_factory.mktemp("ds") / "tiny"
    write_dataset(generate(3, seed=2, points_per_part=200, scene_points=2000), root)
    return root


def test_export_from_dataset_and_from_database_agree(
    run: Callable[..., Any], dataset_dir: Path, tmp_path: Path
) -> None:
    a, b = tmp_path / "a.npz", tmp_path / "b.npz"
    res = run("features", "export", "--out", str(a), "--dataset", str(dataset_dir))
    assert res.exit_code == 0, res.stderr
    assert "tasks (Np=2000" in res.stdout
    assert run("import", str(dataset_dir)).exit_code == 0
    res = run("features", "export", "--out", str(b))  # no --dataset: the database
    assert res.exit_code == 0, res.stderr
    fa, fb = load_bundle(a), load_bundle(b)
    assert fa.n_tasks == fb.n_tasks and fa.n_demos == fb.n_demos
    np.testing.assert_array_equal(np.sort(fa.P.sum(axis=1)), np.sort(fb.P.sum(axis=1)))
    assert sorted(fa.demo_ids.tolist()) == sorted(fb.demo_ids.tolist())  # type: ignore[union-attr]


def test_train_writes_a_loadable_checkpoint(
    run: Callable[..., Any], dataset_dir: Path, tmp_path: Path
) -> None:
    feats = tmp_path / "f.npz"
    res = run("features", "export", "--out", str(feats), "--dataset", str(dataset_dir))
    assert res.exit_code == 0, res.stderr
    out = tmp_path / "ckpt"
    quick = ["--set", "sda_epochs=2", "--set", "pretrain_epochs=2", "--set", "finetune_epochs=3"]
    res = run(
        "train", "--features", str(feats), "--out", str(out), "--quiet", "--seed", "1", *quick
    )
    assert res.exit_code == 0, res.stderr
    summary = json.loads(res.stdout.strip().splitlines()[-1])
    assert summary["checkpoint"] == str(out) and summary["variant"] == "ours"
    ck = load_checkpoint(out)
    bundle = load_bundle(feats)
    assert set(ck.demo_ids.tolist()) <= set(bundle.demo_ids.tolist())  # type: ignore[union-attr]
    assert ck.meta["training"]["train_tasks"] == len(np.unique(bundle.demo_task))


def test_bad_input_exits_2_with_the_file(run: Callable[..., Any], tmp_path: Path) -> None:
    res = run("train", "--features", str(tmp_path / "none.npz"), "--out", str(tmp_path / "c"))
    assert res.exit_code == 2 and "none.npz: no such bundle" in res.stderr
    bad = tmp_path / "bad.npz"
    np.savez(
        bad,
        P=np.zeros((2, 3)),
        L=np.zeros((2, 0)),
        T=np.zeros((0, 15, 8)),
        demo_task=np.zeros(0, np.int64),
        task_fold=np.zeros(2, np.int64),
    )
    res = run("train", "--features", str(bad), "--out", str(tmp_path / "c"))
    assert res.exit_code == 2 and "bad.npz: L has no columns: empty vocabulary" in res.stderr
    res = run("train", "--features", str(bad), "--out", str(tmp_path / "c"), "--variant", "nope")
    assert res.exit_code == 2 and "unknown 'nope'" in res.stderr
    res = run("train", "--features", str(bad), "--out", str(tmp_path / "c"), "--set", "x")
    assert res.exit_code == 2 and "KEY=VALUE" in res.stderr
    res = run(
        "features",
        "export",
        "--out",
        str(tmp_path / "x.npz"),
        "--dataset",
        str(tmp_path / "missing"),
    )
    assert res.exit_code == 2
    assert not (tmp_path / "c").exists()
