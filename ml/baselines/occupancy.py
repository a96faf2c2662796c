"""Geometry recovered from the bundle's point-cloud features ``P``.

A bundle carries only ``P``, not the raw clouds, so the baselines that the paper runs on raw
point clouds (ICP in the task-similarity transfers, shape features of the part classifier,
the voxel cube of the structured SVMs) run on what ``P`` keeps: when ``Np`` is 2,000, ``P`` is
the two 10 x 10 x 10 occupancy grids of ``ml/features.py`` (1 cm voxels over [-5, 5) cm and
2.5 cm voxels over [-12.5, 12.5) cm, part frame, C order ``(grid, ix, iy, iz)``), and the
centre of every occupied voxel stands in for the points that fell in it. With another ``Np``
the features are of unknown meaning and these helpers return None; callers then fall back to
plain vector distances (docs/models.md).
"""

from __future__ import annotations

import numpy as np

from ml.features import GRID_CELLS, N_P, VOXEL_SIZES_M


def is_occupancy(P: np.ndarray) -> bool:
    """Whether ``P`` has the layout of ``ml.features`` occupancy grids (2,000 columns of 0/1)."""
    P = np.asarray(P)
    return P.ndim == 2 and P.shape[1] == N_P and bool(np.isin(P, (0.0, 1.0)).all())


def grids(P: np.ndarray) -> np.ndarray:
    """``P (n, 2000)`` -> ``(n, 2, 10, 10, 10)`` occupancy, grid 0 fine (1 cm), 1 coarse."""
    P = np.asarray(P, dtype=np.float32)
    return P.reshape(len(P), len(VOXEL_SIZES_M), GRID_CELLS, GRID_CELLS, GRID_CELLS)


def voxel_centres(grid: int) -> np.ndarray:
    """Centres (1000, 3) metres, part frame, of grid ``grid``'s voxels in flat C order."""
    size = VOXEL_SIZES_M[grid]
    half = GRID_CELLS * size / 2.0
    axis = -half + (np.arange(GRID_CELLS) + 0.5) * size
    ix, iy, iz = np.meshgrid(axis, axis, axis, indexing="ij")
    return np.stack([ix.ravel(), iy.ravel(), iz.ravel()], axis=1)


_CENTRES = [voxel_centres(g) for g in range(len(VOXEL_SIZES_M))]


def points(p: np.ndarray, *, max_points: int = 300) -> np.ndarray:
    """One row of ``P`` -> stand-in points ``(k, 3)`` metres: centres of occupied voxels.

    Both grids contribute (the fine one gives detail near the part-frame origin, the coarse one
    the extent). More than ``max_points`` are thinned with a fixed stride (deterministic). An
    empty part gives one point at the origin so that distances stay defined.
    """
    cells = GRID_CELLS**3
    parts = [_CENTRES[g][np.asarray(p[g * cells : (g + 1) * cells]) > 0.5] for g in range(2)]
    pts = np.concatenate(parts)
    if len(pts) == 0:
        return np.zeros((1, 3))
    if len(pts) > max_points:
        pts = pts[np.linspace(0, len(pts) - 1, max_points).astype(np.int64)]
    return pts
