"""Issue 4, items 6 and 8: every Table 1 row by name, on features of any size; checkpoints.

* ``--models`` accepts each of the sixteen names of the issue and ``all`` (in Table 1 order);
* every baseline cross-validates on a bundle whose ``P`` (60 columns) and ``L`` (9 columns) are
  not our occupancy grids and vocabulary (features computed elsewhere);
* a checkpoint holds what item 6 lists and loads with pickle switched off.
"""

from __future__ import annotations

import io
import json
import pickle
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from ml import evaluate
from ml.baselines import BASELINES, TABLE_ORDER, select
from ml.baselines.deep import DeepScoringModel
from tests.ml.test_train import quick, tiny_bundle

ISSUE_NAMES = (
    "chance",
    "part_classifier",
    "ssvm",
    "lssvm_kinematic",
    "tasksim_random",
    "tasksim_weights",
    "deep_no_embedding",
    "deep_no_embedding_noise",
    "deep_multimodal_no_embedding",
    "deep_multimodal_no_embedding_noise",
    "lmnn",
    "ours_no_pretraining",
    "ours_sda",
    "ours_no_noise_handling",
    "ours_experts",
    "ours",
)


def test_every_row_of_the_issue_is_a_model_name() -> None:
    assert set(TABLE_ORDER) == set(ISSUE_NAMES) and len(TABLE_ORDER) == 16
    every = select("all")
    assert list(every) == list(TABLE_ORDER)
    for name in ISSUE_NAMES:
        assert list(select(name)) == [name]
        model = every[name]()
        assert model.name == name
        assert isinstance(model.requires, frozenset)
        assert callable(model.fit) and callable(model.predict)
    assert every["part_classifier"]().requires == frozenset({"task_label"})
    assert every["ours_experts"]().requires == frozenset({evaluate.REQUIREMENT_EXPERTS})


def _elsewhere() -> Any:
    """The tiny training bundle (Np = 60, Nl = 9) with part labels, for every baseline."""
    b = tiny_bundle()
    b.task_label = np.array(["push", "turn", "pull"] * (b.n_tasks // 3))
    return b


def _factory(name: str) -> Any:
    if name.startswith("deep_"):  # the same model with a test-sized training budget
        multimodal, noise = "multimodal" in name, name.endswith("_noise")
        return lambda: DeepScoringModel(multimodal=multimodal, noise_handling=noise, max_epochs=2)
    return BASELINES[name]


@pytest.mark.parametrize("name", list(BASELINES))
def test_every_baseline_runs_on_features_of_any_size(name: str) -> None:
    b = _elsewhere()
    assert b.P.shape[1] != 2000 and b.vocabulary is None
    res = evaluate.cross_validate(b, {name: _factory(name)}, folds=3, log=lambda m: None)
    row = res.to_json()["models"][name]
    assert "skipped" not in row and "error" not in row, row
    assert 0.0 <= row["accuracy"]["mean"] <= 1.0
    assert np.isfinite(row["dtw_mt_per_instruction"]["mean"])


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory: pytest.TempPathFactory) -> tuple[Any, Any, Path]:
    from ml.checkpoint import save_checkpoint
    from ml.train import EmbeddingModel

    b = tiny_bundle()
    b.vocabulary = np.array([f"w{k}" for k in range(b.L.shape[1])])
    b.demo_ids = np.array([f"demo-{j}" for j in range(b.n_demos)])
    m = EmbeddingModel(quick())
    m.fit(b, np.unique(b.demo_task), seed=0)
    return b, m, save_checkpoint(m, b, tmp_path_factory.mktemp("ck") / "ckpt")


def test_checkpoint_holds_what_item_6_lists(checkpoint: tuple[Any, Any, Path]) -> None:
    b, m, root = checkpoint
    meta = json.loads((root / "meta.json").read_text())
    for key in (
        "config",
        "net",
        "vocabulary",
        "thresholds",
        "feature_spec",
        "training",
        "metrics",
        "versions",
    ):
        assert key in meta, key
    assert meta["feature_spec"]["point_cloud"]["voxel_m"] == [0.01, 0.025]
    assert meta["feature_spec"]["trajectory"]["m"] == 15
    assert meta["training"]["train_tasks"] == b.n_tasks
    assert meta["training"]["bundle_demos"] == b.n_demos
    with np.load(root / "library.npz", allow_pickle=False) as lib:
        assert lib["embeddings"].shape == (len(m.library), 50)
        assert lib["demo_ids"].tolist() == b.demo_ids[m.library].tolist()
        np.testing.assert_array_equal(lib["trajectories"], b.T[m.library])


def test_checkpoint_loads_with_pickle_switched_off(
    checkpoint: tuple[Any, Any, Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    from ml.checkpoint import load_checkpoint

    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError("a checkpoint must load without unpickling")

    b, m, root = checkpoint
    monkeypatch.setattr(pickle, "load", refuse)
    monkeypatch.setattr(pickle, "loads", refuse)
    monkeypatch.setattr(pickle, "Unpickler", refuse)
    ck = load_checkpoint(root)
    np.testing.assert_array_equal(ck.embeddings, m.library_emb)
    rows = ck.index().query_batch(b.P, b.L)
    assert ck.demo_ids[rows].tolist() == b.demo_ids[m.predict(b, np.arange(b.n_tasks))].tolist()


def test_a_pickled_library_is_refused(checkpoint: tuple[Any, Any, Path], tmp_path: Path) -> None:
    import shutil

    from ml.checkpoint import load_checkpoint

    _, _, root = checkpoint
    bad = tmp_path / "bad"
    shutil.copytree(root, bad)
    with np.load(bad / "library.npz", allow_pickle=False) as lib:
        arrays = {k: lib[k] for k in lib.files}
    arrays["demo_ids"] = np.array(list(arrays["demo_ids"]), dtype=object)  # needs pickle
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    (bad / "library.npz").write_bytes(buf.getvalue())
    with pytest.raises(ValueError, match="library.npz"):
        load_checkpoint(bad)


def _with_test_only_word(used: bool) -> Any:
    """The tiny bundle plus one vocabulary column that only fold 0's (test) tasks may use."""
    from ml.bundle import Bundle

    b = _elsewhere()
    extra = np.zeros((b.n_tasks, 1), np.float32)
    if used:
        extra[b.task_fold == 0] = 1.0
    return Bundle(**{**b.arrays(), "L": np.concatenate([b.L, extra], axis=1)})


class SeesL:
    """Records the L rows it is given at fit and at predict time."""

    name = "sees_l"
    requires: frozenset[str] = frozenset()
    seen: list[tuple[np.ndarray, np.ndarray]] = []

    def fit(self, bundle: Any, train_tasks: np.ndarray, *, seed: int) -> None:
        self.train = np.asarray(train_tasks)
        self.fit_L = np.asarray(bundle.L).copy()

    def predict(self, bundle: Any, test_tasks: np.ndarray) -> np.ndarray:
        SeesL.seen.append((self.fit_L, np.asarray(bundle.L).copy()))
        first = np.flatnonzero(np.isin(bundle.demo_task, self.train))[0]
        return np.full(len(test_tasks), first, dtype=np.int64)


def test_every_model_gets_the_training_vocabulary_of_its_fold() -> None:
    b = _with_test_only_word(used=True)
    SeesL.seen = []
    evaluate.cross_validate(b, {"sees_l": SeesL}, folds=3, log=lambda m: None)
    assert len(SeesL.seen) == 3
    for fold, (fit_l, predict_l) in enumerate(SeesL.seen):
        np.testing.assert_array_equal(fit_l, predict_l)  # one view for both calls
        if fold == 0:  # the word no training instruction uses is unknown: zero everywhere
            assert not fit_l[:, -1].any()
        else:  # fold 0's tasks are training tasks here: the word is known
            np.testing.assert_array_equal(fit_l[:, -1], b.L[:, -1])
        np.testing.assert_array_equal(fit_l[:, :-1], b.L[:, :-1])
    assert b.L[:, -1].any()  # the bundle itself is untouched


@pytest.mark.parametrize("name", ["tasksim_weights", "deep_multimodal_no_embedding", "ours"])
def test_a_word_only_test_instructions_use_changes_no_prediction(name: str) -> None:
    from ml.train import EmbeddingModel

    def make() -> Any:
        if name == "ours":
            return EmbeddingModel(quick())
        return _factory(name)()

    rows = []
    for used in (True, False):
        b = _with_test_only_word(used)
        res = evaluate.cross_validate(b, {name: make}, folds=3, log=lambda m: None)
        rows.append(res.to_json()["models"][name]["per_fold"][0])
    for key in ("accuracy", "dtw_mt_per_instruction"):
        assert rows[0][key] == rows[1][key], (key, rows)
