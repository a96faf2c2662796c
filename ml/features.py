"""Fixed-length inputs from raw point clouds, instructions and trajectories (paper, "Data
Pre-processing").

Point cloud -> occupancy (:func:`occupancy`)
    The part's points are moved into the part frame (``p_part = R^T (p_world - origin)``, the
    frame of ``ml/frames.py`` stored on every part) and binned into two 10 x 10 x 10 grids centred
    on the part-frame origin: voxels of 1 cm (the cube [-5, 5) cm on each axis) and of 2.5 cm
    (the cube [-12.5, 12.5) cm). A voxel is 1 when at least one point falls in it, else 0. The
    vector is ``concat(fine.ravel(), coarse.ravel())`` with C order ``(ix, iy, iz)``, so the flat
    index of voxel (ix, iy, iz) of grid g (0 fine, 1 coarse) is ``1000 g + 100 ix + 10 iy + iz``;
    voxel ``ix`` covers ``[-half + ix * size, -half + (ix + 1) * size)``. Points outside a grid
    are ignored by that grid. Only the part's own points are used (the paper's p is "only the
    part of an object").

Instruction -> bag of words (:class:`Vocabulary`)
    Lower-cased word tokens (scikit-learn's ``CountVectorizer`` token pattern, two or more
    letters or digits), scikit-learn's ``ENGLISH_STOP_WORDS`` removed, binary presence over a
    vocabulary fitted on the training instructions; a word not in the vocabulary is ignored.

Trajectory -> vector (:func:`trajectory_vector`)
    Smoothed at 1 cm / 5 degree steps, resampled to m = 15 waypoints keeping the gripper-state
    sequence (``ml/trajectory.py``), then each waypoint becomes [3 gripper one-hot, 3 translation
    (m), 4 quaternion x-y-z-w with w >= 0] -> 150 numbers.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation
from sklearn.feature_extraction.text import ENGLISH_STOP_WORDS, CountVectorizer

GRID_CELLS = 10  # voxels per axis, both grids
VOXEL_SIZES_M = (0.01, 0.025)  # fine and coarse voxel edge, metres
N_P = len(VOXEL_SIZES_M) * GRID_CELLS**3  # 2,000
M_WAYPOINTS = 15  # waypoints after resampling
WAYPOINT_DIM = 10  # 3 gripper one-hot + 3 translation + 4 quaternion
N_TAU = M_WAYPOINTS * WAYPOINT_DIM  # 150
TOKEN_PATTERN = r"(?u)\b\w\w+\b"

FEATURE_SPEC = {
    "point_cloud": {
        "kind": "occupancy",
        "frame": "part",
        "cells": GRID_CELLS,
        "voxel_m": list(VOXEL_SIZES_M),
        "centre": "part-frame origin",
        "order": "grid, ix, iy, iz (C order)",
    },
    "language": {
        "kind": "bag-of-words",
        "binary": True,
        "stop_words": "sklearn ENGLISH_STOP_WORDS",
        "token_pattern": TOKEN_PATTERN,
    },
    "trajectory": {
        "kind": "waypoints",
        "m": M_WAYPOINTS,
        "smooth": {"step_t_m": 0.01, "step_r_deg": 5.0},
        "layout": "gripper one-hot (3), t (3), q xyzw w>=0 (4)",
    },
}


def to_part_frame(points: np.ndarray, origin: Sequence[float], q: Sequence[float]) -> np.ndarray:
    """World points (n, 3) -> part frame (n, 3); ``q`` x-y-z-w is the part frame's rotation."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    rot = Rotation.from_quat(np.asarray(q, dtype=np.float64))
    return rot.inv().apply(pts - np.asarray(origin, dtype=np.float64))


def occupied_voxels(points_part: np.ndarray) -> np.ndarray:
    """Flat indices (sorted, unique, int64) of the occupied voxels of points in the part frame."""
    pts = np.asarray(points_part, dtype=np.float64).reshape(-1, 3)
    if not np.all(np.isfinite(pts)):
        raise ValueError("point cloud has NaN or infinite coordinates")
    out = []
    for g, size in enumerate(VOXEL_SIZES_M):
        half = GRID_CELLS * size / 2.0
        idx = np.floor((pts + half) / size).astype(np.int64)  # (n, 3)
        inside = np.all((idx >= 0) & (idx < GRID_CELLS), axis=1)
        idx = idx[inside]
        flat = g * GRID_CELLS**3 + (idx[:, 0] * GRID_CELLS + idx[:, 1]) * GRID_CELLS + idx[:, 2]
        out.append(flat)
    return np.unique(np.concatenate(out))


def occupancy(points_part: np.ndarray) -> np.ndarray:
    """Part-frame points (n, 3) -> occupancy vector (2000,) float32 of 0/1."""
    vec = np.zeros(N_P, dtype=np.float32)
    vec[occupied_voxels(points_part)] = 1.0
    return vec


def part_occupancy(
    points_world: np.ndarray, origin: Sequence[float], q: Sequence[float]
) -> np.ndarray:
    """World points of one part and its frame -> occupancy vector (2000,) float32."""
    return occupancy(to_part_frame(points_world, origin, q))


def _analyzer():
    """The tokenizer shared by fitting and transforming: lower case, stop words removed."""
    vec = CountVectorizer(stop_words=sorted(ENGLISH_STOP_WORDS), token_pattern=TOKEN_PATTERN)
    return vec.build_analyzer()


@dataclass
class Vocabulary:
    """A fitted bag-of-words vocabulary: ``words[k]`` is column k of the language vector."""

    words: list[str]

    def __post_init__(self) -> None:
        if not self.words:
            raise ValueError("empty vocabulary: the instructions hold only stop words or nothing")
        if len(set(self.words)) != len(self.words):
            raise ValueError("vocabulary has duplicate words")
        self._index = {w: k for k, w in enumerate(self.words)}
        self._analyzer = _analyzer()

    @classmethod
    def fit(cls, texts: Iterable[str]) -> Vocabulary:
        """Fit on training instructions (stop words removed); ValueError if nothing is left."""
        texts = list(texts)
        vec = CountVectorizer(stop_words=sorted(ENGLISH_STOP_WORDS), token_pattern=TOKEN_PATTERN)
        try:
            vec.fit(texts)
        except ValueError as exc:  # sklearn: "empty vocabulary; perhaps ... only stop words"
            raise ValueError(
                f"empty vocabulary from {len(texts)} instruction(s): nothing but stop words"
            ) from exc
        return cls(words=sorted(vec.vocabulary_))

    def tokens(self, text: str) -> list[str]:
        """Lower-cased tokens of ``text`` with stop words removed (unknown words kept)."""
        return self._analyzer(text)

    def transform(self, texts: Sequence[str]) -> np.ndarray:
        """Texts -> (len(texts), len(words)) float32 binary presence; unknown words ignored."""
        out = np.zeros((len(texts), len(self.words)), dtype=np.float32)
        for i, text in enumerate(texts):
            for tok in self.tokens(text):
                k = self._index.get(tok)
                if k is not None:
                    out[i, k] = 1.0
        return out


def waypoint_vectors(traj: np.ndarray) -> np.ndarray:
    """Contract array (m, 8) -> (m, 10): gripper one-hot, translation, quaternion with w >= 0."""
    traj = np.asarray(traj, dtype=np.float64)
    if traj.ndim != 2 or traj.shape[1] != 8:
        raise ValueError(f"trajectory must be (m, 8), got {traj.shape}")
    g = traj[:, 0].astype(np.int64)
    if np.any((g < 0) | (g > 2)) or np.any(traj[:, 0] != g):
        raise ValueError("gripper state must be 0, 1 or 2")
    q = traj[:, 4:8].copy()
    q[q[:, 3] < 0] *= -1.0
    out = np.zeros((len(traj), WAYPOINT_DIM), dtype=np.float64)
    out[np.arange(len(traj)), g] = 1.0
    out[:, 3:6] = traj[:, 1:4]
    out[:, 6:10] = q
    return out


def resampled(traj: np.ndarray, m: int = M_WAYPOINTS) -> np.ndarray:
    """Smooth at 1 cm / 5 degrees, then resample to ``m`` waypoints: (m, 8) float64."""
    from ml import trajectory as tr

    return tr.resample(tr.smooth(tr.validate(traj)), m)


def trajectory_vector(traj: np.ndarray, m: int = M_WAYPOINTS) -> np.ndarray:
    """Raw trajectory (k, 8) -> flat feature vector (m * 10,) float32."""
    return waypoint_vectors(resampled(traj, m)).astype(np.float32).ravel()


def trajectory_vectors_from_fixed(T: np.ndarray) -> np.ndarray:
    """Bundle trajectories (n, m, 8), already resampled -> (n, m * 10) float32 vectors."""
    T = np.asarray(T)
    if T.ndim != 3 or T.shape[2] != 8:
        raise ValueError(f"T must be (n, m, 8), got {T.shape}")
    n, m, _ = T.shape
    if n == 0:
        return np.zeros((0, m * WAYPOINT_DIM), dtype=np.float32)
    flat = waypoint_vectors(T.reshape(n * m, 8))
    return flat.reshape(n, m * WAYPOINT_DIM).astype(np.float32)
