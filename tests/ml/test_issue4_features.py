"""Issue 4, items 1-2 and 6: the features a bundle carries, recomputed independently.

* ``bundle_from_dataset`` (what ``robobarista features export`` writes) holds, per task, the
  two occupancy grids of its part's own points in the part frame, the bag of words of its
  instruction, and per kept demo the 15-waypoint resampling of its smoothed trajectory
  (paper, "Data Pre-processing");
* the vocabulary acts as one fitted on the *training* instructions: a word that only test
  instructions use changes nothing in a fitted model (unknown words ignored);
* a checkpoint's vocabulary encodes new text exactly as the bundle did.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from ml import features
from ml import trajectory as tr
from ml.bundle import Bundle, bundle_from_dataset, bundle_hash, load_bundle
from ml.dataset import Dataset
from tests.ml.test_train import quick, tiny_bundle


@pytest.fixture(scope="module")
def dataset() -> Dataset:
    from ml.synthetic import generate

    ds = generate(3, seed=4, points_per_part=150, scene_points=400)
    # one rejected crowd demonstration, which the bundle must leave out
    crowd = [d for d in ds.demonstrations if d.source == "crowd"]
    ds.demonstrations[ds.demonstrations.index(crowd[0])] = replace(crowd[0], status="rejected")
    return ds


@pytest.fixture(scope="module")
def bundle(dataset: Dataset) -> Bundle:
    return bundle_from_dataset(dataset)


def _grid_by_loops(points_part: np.ndarray) -> np.ndarray:
    """Occupancy recomputed voxel by voxel with explicit bounds (independent of ml.features)."""
    out = np.zeros(2000, dtype=np.float32)
    for g, size in enumerate((0.01, 0.025)):
        lo = -5 * size
        for x, y, z in points_part:
            ix, iy, iz = (int(np.floor((c - lo) / size)) for c in (x, y, z))
            if all(0 <= i < 10 for i in (ix, iy, iz)):
                out[g * 1000 + ix * 100 + iy * 10 + iz] = 1.0
    return out


def test_point_cloud_features_are_the_part_s_own_points_in_its_frame(
    dataset: Dataset, bundle: Bundle
) -> None:
    from scipy.spatial.transform import Rotation

    parts = {p.id: p for p in dataset.parts}
    assert bundle.P.shape == (len(dataset.instructions), 2000)
    for k, ins in enumerate(dataset.instructions):
        part = parts[ins.part]
        pts = dataset.clouds[part.cloud].points
        local = Rotation.from_quat(part.q).inv().apply(pts - np.asarray(part.origin))
        want = _grid_by_loops(local)
        assert want.sum() > 0
        np.testing.assert_array_equal(bundle.P[k], want)


def test_grid_edges_are_half_open() -> None:
    # fine grid [-5, 5) cm: -5 cm is in voxel 0, +5 cm is outside; coarse [-12.5, 12.5) cm.
    # (A point exactly on an inner voxel boundary lands on either side within 1 ulp of float
    # arithmetic; the outer edges are exact.)
    assert features.occupied_voxels(np.array([[-0.05, 0.0, 0.0]]))[0] == 55
    assert (features.occupied_voxels(np.array([[0.05, 0.0, 0.0]])) >= 1000).all()
    assert features.occupied_voxels(np.array([[0.0499, 0.0, 0.0]]))[0] == 955
    assert features.occupied_voxels(np.array([[-0.125, 0.0, 0.0]])).tolist() == [1055]
    assert features.occupied_voxels(np.array([[0.1249, 0.0, 0.0]])).tolist() == [1955]
    assert features.occupied_voxels(np.array([[0.125, 0.0, 0.0]])).tolist() == []


def test_language_features_are_a_stop_word_free_bag_of_words(
    dataset: Dataset, bundle: Bundle
) -> None:
    from sklearn.feature_extraction.text import ENGLISH_STOP_WORDS

    assert bundle.vocabulary is not None
    words = bundle.vocabulary.tolist()
    assert words == sorted(set(words)) and not set(words) & ENGLISH_STOP_WORDS
    for k, ins in enumerate(dataset.instructions):
        tokens = {w.lower() for w in ins.text.replace(",", " ").replace(".", " ").split()}
        present = {words[c] for c in np.flatnonzero(bundle.L[k])}
        assert present == {w for w in tokens if w in words}, ins.text
        assert set(np.unique(bundle.L[k])) <= {0.0, 1.0}


def test_trajectory_features_are_smoothed_and_resampled_to_15(
    dataset: Dataset, bundle: Bundle
) -> None:
    kept = [d for d in dataset.demonstrations if d.status != "rejected"]
    assert bundle.n_demos == len(kept) == len(dataset.demonstrations) - 1
    assert bundle.demo_ids is not None and bundle.demo_ids.tolist() == [d.id for d in kept]
    assert bundle.T.shape == (len(kept), 15, 8)
    for j, d in enumerate(kept):
        smooth = tr.smooth(tr.validate(d.waypoints))
        np.testing.assert_allclose(bundle.dense(j), smooth)
        np.testing.assert_allclose(bundle.T[j], tr.resample(smooth, 15))
        assert bundle.sources()[j] == (1 if d.source == "expert" else 0)
    vec = features.trajectory_vectors_from_fixed(bundle.T)
    assert vec.shape == (len(kept), 150)  # 15 x (3 gripper one-hot + 3 t + 4 q)


def test_optional_keys_of_a_dataset_bundle(dataset: Dataset, bundle: Bundle) -> None:
    parts = {p.id: p for p in dataset.parts}
    folds = {o.id: o.fold for o in dataset.objects}
    ins = dataset.instructions
    assert bundle.task_manual is not None and bundle.task_manual.tolist() == [i.manual for i in ins]
    assert bundle.task_object is not None and bundle.task_object.tolist() == [i.object for i in ins]
    assert bundle.task_label is not None
    assert bundle.task_label.tolist() == [parts[i.part].label or "" for i in ins]
    assert bundle.task_fold.tolist() == [folds[i.object] for i in ins]
    assert bundle.task_text is not None and bundle.task_text.tolist() == [i.text for i in ins]


def test_features_export_from_a_dataset_directory(
    dataset: Dataset, bundle: Bundle, tmp_path: Path
) -> None:
    from app.cli import cli
    from ml.dataset import read_dataset, write_dataset

    root = tmp_path / "ds"
    write_dataset(dataset, root)
    out = tmp_path / "F.npz"
    res = CliRunner().invoke(cli, ["features", "export", "--out", str(out), "--dataset", str(root)])
    assert res.exit_code == 0, res.output
    with np.load(out, allow_pickle=False) as z:
        assert str(z["format"]) == "robobarista-features" and int(z["version"]) == 1
    assert bundle_hash(load_bundle(out)) == bundle_hash(bundle_from_dataset(read_dataset(root)))


def test_a_word_only_test_instructions_use_changes_nothing_in_a_fit() -> None:
    from ml.train import EmbeddingModel

    b = tiny_bundle()
    train, test = np.flatnonzero(b.task_fold != 0), np.flatnonzero(b.task_fold == 0)
    # an extra vocabulary column that only the test instructions use
    L = np.concatenate([b.L, np.zeros((b.n_tasks, 1), np.float32)], axis=1)
    L[test, -1] = 1.0
    b = Bundle(**{**{k: v for k, v in b.arrays().items()}, "L": L})
    m = EmbeddingModel(quick())
    m.fit(b, train, seed=0)
    with_word = m.embed_tasks(b, test)
    without = Bundle(**{**b.arrays(), "L": np.where(np.arange(L.shape[1]) == L.shape[1] - 1, 0, L)})
    np.testing.assert_array_equal(with_word, m.embed_tasks(without, test))
    # while a word the training instructions do use does change the embedding
    used = int(np.flatnonzero(b.L[train].any(axis=0))[0])
    flipped = L.copy()
    flipped[test, used] = 1.0 - flipped[test, used]
    assert not np.allclose(with_word, m.embed_tasks(Bundle(**{**b.arrays(), "L": flipped}), test))


def test_a_checkpoint_encodes_new_text_as_the_bundle_did(bundle: Bundle, tmp_path: Path) -> None:
    from ml.checkpoint import load_checkpoint, save_checkpoint
    from ml.train import EmbeddingModel

    m = EmbeddingModel(quick(sda_epochs=1, pretrain_epochs=1, pretrain_tau_epochs=1))
    m.fit(bundle, np.unique(bundle.demo_task), seed=0)
    ck = load_checkpoint(save_checkpoint(m, bundle, tmp_path / "ck"))
    vocab = ck.vocabulary()
    assert vocab is not None and bundle.task_text is not None
    texts = bundle.task_text.tolist()
    np.testing.assert_array_equal(vocab.transform(texts), bundle.L)
    # unknown words are ignored: the same instruction with invented words encodes the same
    noisy = [f"{t} zyxwv qwertyuiop" for t in texts]
    np.testing.assert_array_equal(vocab.transform(noisy), bundle.L)
    # and a query built from the text alone transfers what the fitted model predicts
    index = ck.index()
    tasks = np.arange(bundle.n_tasks)
    rows = index.query_batch(bundle.P, vocab.transform(texts))
    assert ck.demo_ids[rows].tolist() == bundle.demo_ids[m.predict(bundle, tasks)].tolist()  # type: ignore[index]
