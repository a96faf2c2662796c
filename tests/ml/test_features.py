"""ml/features.py: occupancy grids (hand-computed voxels), bag of words, trajectory vectors."""

from __future__ import annotations

import numpy as np
import pytest

from ml import features
from ml.features import N_P, Vocabulary, occupancy, occupied_voxels, to_part_frame


def test_grid_shapes_and_sizes() -> None:
    assert N_P == 2000
    vec = occupancy(np.zeros((0, 3)))
    assert vec.shape == (2000,) and vec.dtype == np.float32 and vec.sum() == 0


def test_voxel_indexing_by_hand() -> None:
    # fine grid: 1 cm voxels over [-5, 5) cm; coarse: 2.5 cm voxels over [-12.5, 12.5) cm
    pts = np.array(
        [
            [0.0005, 0.0005, 0.0005],  # fine (5,5,5) -> 555 ; coarse (5,5,5) -> 1555
            [-0.0499, -0.0499, -0.0499],  # fine (0,0,0) -> 0 ; coarse (3,3,3) -> 1333
            [0.049, -0.001, 0.0],  # fine (9,4,5) -> 945 ; coarse (6,4,5) -> 1645
            [0.12, 0.0, 0.0],  # outside fine ; coarse (9,5,5) -> 1955
            [0.2, 0.0, 0.0],  # outside both
        ]
    )
    assert occupied_voxels(pts).tolist() == sorted([555, 0, 945, 1555, 1333, 1645, 1955])
    vec = occupancy(pts)
    assert vec[[555, 0, 945, 1555, 1333, 1645, 1955]].tolist() == [1.0] * 7
    assert vec.sum() == 7


def test_points_beyond_a_grid_edge_are_ignored_by_that_grid() -> None:
    # 5.01 cm is outside the fine grid ([-5, 5) cm), inside coarse voxel ix = 7
    assert occupied_voxels(np.array([[0.0501, 0.0, 0.0]])).tolist() == [1000 + 700 + 55]
    # -12.6 cm is outside both
    assert occupied_voxels(np.array([[-0.126, 0.0, 0.0]])).tolist() == []


def test_part_frame_transform() -> None:
    # part frame rotated 90 degrees about z and moved to (1, 2, 3): world x+ is part y-
    q = np.array([0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)])
    origin = np.array([1.0, 2.0, 3.0])
    local = to_part_frame(np.array([[1.02, 2.0, 3.0]]), origin, q)
    np.testing.assert_allclose(local, [[0.0, -0.02, 0.0]], atol=1e-12)
    vec = features.part_occupancy(np.array([[1.02, 2.0, 3.0]]), origin, q)
    assert occupied_voxels(local).tolist() == np.flatnonzero(vec).tolist()


def test_nan_points_rejected() -> None:
    with pytest.raises(ValueError, match="NaN"):
        occupancy(np.array([[np.nan, 0.0, 0.0]]))


def test_bag_of_words_stop_words_and_unknown() -> None:
    vocab = Vocabulary.fit(["Push down on the handle", "Rotate the knob to the left"])
    # "down", "on", "the", "to" are stop words
    assert vocab.words == ["handle", "knob", "left", "push", "rotate"]
    x = vocab.transform(["push the KNOB, push it", "open the fridge"])
    assert x.shape == (2, 5) and x.dtype == np.float32
    assert x[0].tolist() == [0, 1, 0, 1, 0]  # binary presence, case folded
    assert x[1].sum() == 0  # unknown words ignored


def test_empty_vocabulary_is_a_clear_error() -> None:
    with pytest.raises(ValueError, match="empty vocabulary"):
        Vocabulary.fit(["the", "and of it"])
    with pytest.raises(ValueError, match="empty vocabulary"):
        Vocabulary([])


def test_trajectory_vector_layout() -> None:
    traj = np.array(
        [
            [0, 0.0, 0.0, 0.1, 0, 0, 0, -1.0],  # q = -identity -> flipped to w >= 0
            [1, 0.0, 0.0, 0.0, 0, 0, 0, 1.0],
            [2, 0.05, 0.0, 0.0, 0, 0, 0, 1.0],
        ]
    )
    vec = features.trajectory_vector(traj)
    assert vec.shape == (150,) and vec.dtype == np.float32
    rows = vec.reshape(15, 10)
    assert np.all(rows[:, :3].sum(axis=1) == 1)  # one-hot gripper
    assert rows[0, 0] == 1 and rows[-1, 2] == 1  # open first, holding last: sequence kept
    assert np.all(rows[:, 9] >= 0)
    np.testing.assert_allclose(rows[0, 3:6], [0, 0, 0.1])
    np.testing.assert_allclose(rows[-1, 3:6], [0.05, 0, 0])


def test_fixed_vectors_match_single() -> None:
    T = np.zeros((2, 15, 8))
    T[:, :, 7] = 1.0
    T[1, :, 1] = np.linspace(0, 0.1, 15)
    T[1, 7:, 0] = 1
    out = features.trajectory_vectors_from_fixed(T)
    assert out.shape == (2, 150)
    np.testing.assert_allclose(out[1], features.waypoint_vectors(T[1]).ravel())
    with pytest.raises(ValueError, match="gripper"):
        features.waypoint_vectors(np.array([[3, 0, 0, 0, 0, 0, 0, 1.0]]))
