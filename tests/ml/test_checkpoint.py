"""ml/checkpoint.py: round trip gives the same predictions; metadata; atomic; no pickle."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from ml.checkpoint import load_checkpoint, save_checkpoint
from ml.train import EmbeddingModel
from tests.ml.test_train import quick, tiny_bundle


@pytest.fixture(scope="module")
def fitted() -> tuple:
    b = tiny_bundle()
    b.vocabulary = np.array([f"w{k}" for k in range(b.L.shape[1])])
    b.demo_ids = np.array([f"d{j:03d}" for j in range(b.n_demos)])
    m = EmbeddingModel(quick())
    m.fit(b, np.flatnonzero(b.task_fold != 0), seed=0)
    return b, m


def test_round_trip_same_predictions(tmp_path: Path, fitted: tuple) -> None:
    b, m = fitted
    test = np.flatnonzero(b.task_fold == 0)
    out = save_checkpoint(m, b, tmp_path / "ckpt")
    names = sorted(p.name for p in out.iterdir())
    assert names == ["library.npz", "meta.json", "model.safetensors"]
    ck = load_checkpoint(out)
    rows = ck.index().query_batch(b.P[test], b.L[test])
    pred = m.predict(b, test)
    assert ck.demo_ids[rows].tolist() == b.demo_ids[pred].tolist()
    np.testing.assert_array_equal(ck.trajectories[rows], b.T[pred])
    np.testing.assert_allclose(ck.embeddings, m.library_emb)
    single = [ck.index().query(b.P[t], b.L[t]) for t in test]
    assert single == rows.tolist()
    assert ck.dense is None  # the tiny bundle has no dense trajectories


def test_meta_contents(tmp_path: Path, fitted: tuple) -> None:
    b, m = fitted
    meta = json.loads((save_checkpoint(m, b, tmp_path / "c") / "meta.json").read_text())
    assert meta["format"] == "robobarista-checkpoint" and meta["name"] == "ours"
    assert meta["vocabulary"] == b.vocabulary.tolist()
    assert meta["thresholds"] == {"t_s": 5.0, "t_d": 10.0}
    assert meta["feature_spec"]["n_p"] == 60 and meta["feature_spec"]["m"] == 15
    assert len(meta["training"]["bundle_sha256"]) == 64
    assert meta["training"]["library"] == len(m.library)
    assert meta["net"]["h3"] == 50 and meta["config"]["pretrain"] == "ours"
    assert {"python", "numpy", "torch"} <= set(meta["versions"])
    assert meta["metrics"]["val_dtw_mt"] == pytest.approx(m.val_score)


def test_overwrite_is_whole_and_leaves_no_temp(tmp_path: Path, fitted: tuple) -> None:
    b, m = fitted
    out = tmp_path / "ckpt"
    out.mkdir()
    (out / "stale.txt").write_text("old")
    save_checkpoint(m, b, out)
    assert not (out / "stale.txt").exists()
    assert [p.name for p in tmp_path.iterdir()] == ["ckpt"]


def test_load_errors(tmp_path: Path, fitted: tuple) -> None:
    b, m = fitted
    with pytest.raises(ValueError, match="missing model.safetensors"):
        load_checkpoint(tmp_path)
    out = save_checkpoint(m, b, tmp_path / "c")
    (out / "meta.json").write_text("{not json")
    with pytest.raises(ValueError, match="meta.json:1"):
        load_checkpoint(out)
    out = save_checkpoint(m, b, tmp_path / "d")
    (out / "model.safetensors").write_bytes(b"garbage")
    with pytest.raises(ValueError, match="model.safetensors"):
        load_checkpoint(out)
    out = save_checkpoint(m, b, tmp_path / "e")
    arrays = dict(np.load(out / "library.npz"))
    arrays["demo_ids"] = np.array([{"a": 1}] * len(arrays["demo_ids"]), dtype=object)
    np.savez(out / "library.npz", **arrays)
    with pytest.raises(ValueError, match="library.npz"):  # object arrays would need pickle
        load_checkpoint(out)
