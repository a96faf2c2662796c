"""ml/bundle.py: validation (clear ValueError before training), round trip, from a dataset."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ml.bundle import Bundle, bundle_from_dataset, bundle_hash, load_bundle, save_bundle


def _arrays(n_tasks: int = 4, n_demos: int = 6, n_p: int = 7, n_l: int = 5) -> dict:
    rng = np.random.default_rng(0)
    T = np.zeros((n_demos, 15, 8))
    T[..., 7] = 1.0
    T[..., 1:4] = rng.normal(size=(n_demos, 15, 3)) * 0.01
    return {
        "P": (rng.random((n_tasks, n_p)) < 0.5).astype(np.float32),
        "L": (rng.random((n_tasks, n_l)) < 0.5).astype(np.float32),
        "T": T,
        "demo_task": np.arange(n_demos) % n_tasks,
        "task_fold": np.arange(n_tasks) % 2,
    }


def test_any_sizes_accepted_and_round_trip(tmp_path: Path) -> None:
    b = Bundle(
        **_arrays(n_p=13, n_l=3),
        demo_source=np.array([0, 0, 1, 0, 0, 1]),
        task_manual=np.array(["m1", "m1", "m2", "m3"]),
    )
    path = tmp_path / "f.npz"
    save_bundle(b, path)
    back = load_bundle(path)
    assert back.P.shape == (4, 13) and back.L.shape == (4, 3)
    assert back.task_manual is not None and back.task_manual.tolist() == ["m1", "m1", "m2", "m3"]
    assert bundle_hash(back) == bundle_hash(b)
    assert back.has("experts") and back.sources().tolist() == [0, 0, 1, 0, 0, 1]
    with np.load(path, allow_pickle=False) as z:  # no object arrays anywhere
        assert all(z[k].dtype != object for k in z.files)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"L": np.zeros((3, 5), np.float32)}, "L has 3 rows but P has 4"),
        ({"demo_task": np.array([0, 1, 2])}, "demo_task has length 3"),
        ({"task_fold": np.array([0, 1])}, "task_fold has length 2"),
        ({"L": np.zeros((4, 0), np.float32)}, "empty vocabulary"),
        ({"demo_task": np.array([0, 1, 2, 3, 4, 9])}, "outside"),
        ({"P": np.full((4, 7), np.nan, np.float32)}, "P has NaN"),
        ({"T": np.full((6, 15, 8), np.nan)}, "T has NaN"),
        ({"T": np.zeros((6, 15, 7))}, r"\(n_demos, m, 8\)"),
        ({"T": np.zeros((6, 15, 8))}, "zero-length quaternion"),
        (
            {
                "P": np.zeros((0, 7), np.float32),
                "L": np.zeros((0, 5), np.float32),
                "task_fold": np.zeros(0, np.int64),
            },
            "no tasks",
        ),
    ],
)
def test_bad_bundles_fail_clearly(change: dict, message: str) -> None:
    arrays = {**_arrays(), **change}
    with pytest.raises(ValueError, match=message):
        Bundle(**arrays)


def test_optional_arrays_checked() -> None:
    with pytest.raises(ValueError, match="demo_source must be 0"):
        Bundle(**_arrays(), demo_source=np.full(6, 3))
    with pytest.raises(ValueError, match="vocabulary has length 2"):
        Bundle(**_arrays(), vocabulary=np.array(["a", "b"]))
    with pytest.raises(ValueError, match="come together"):
        Bundle(**_arrays(), T_dense=np.zeros((3, 8)))
    with pytest.raises(ValueError, match="T_dense_offsets must start at 0"):
        dense = np.zeros((6, 8))
        dense[:, 7] = 1
        Bundle(**_arrays(), T_dense=dense, T_dense_offsets=np.array([0, 1, 2, 3, 4, 5, 7]))


def test_load_errors_name_the_file(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="no such bundle"):
        load_bundle(tmp_path / "missing.npz")
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="bad.npz: not a readable"):
        load_bundle(bad)
    partial = tmp_path / "partial.npz"
    arrays = _arrays()
    del arrays["task_fold"]
    np.savez(partial, **arrays)
    with pytest.raises(ValueError, match="partial.npz: bundle lacks required array"):
        load_bundle(partial)
    nan = tmp_path / "nan.npz"
    arrays = _arrays()
    arrays["L"][1, 2] = np.nan
    np.savez(nan, **arrays)
    with pytest.raises(ValueError, match="nan.npz: L has NaN"):
        load_bundle(nan)


def test_select_demos_keeps_tasks() -> None:
    b = Bundle(**_arrays(), demo_source=np.array([0, 1, 0, 1, 0, 1]))
    sub = b.select_demos(b.sources() == 0)
    assert sub.n_tasks == 4 and sub.n_demos == 3
    assert sub.demo_task.tolist() == [0, 2, 0]


def test_from_synthetic_dataset() -> None:
    from ml.synthetic import generate

    ds = generate(3, seed=1, points_per_part=200, scene_points=2000)
    b = bundle_from_dataset(ds)
    assert b.n_tasks == len(ds.instructions)
    assert b.P.shape[1] == 2000 and b.P.sum() > 0
    assert b.vocabulary is not None and len(b.vocabulary) == b.L.shape[1] > 0
    assert b.T.shape[1:] == (15, 8)
    assert b.T_dense is not None and b.T_dense_offsets is not None
    assert b.demo_source is not None and set(b.demo_source.tolist()) <= {0, 1}
    assert (b.L.sum(axis=1) > 0).all()  # every instruction has a non-stop word
    # each task's fold is its object's fold
    folds = {o.id: o.fold for o in ds.objects}
    assert b.task_fold.tolist() == [folds[i.object] for i in ds.instructions]
