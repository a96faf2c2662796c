"""Joint features of the structured-SVM baselines (paper, "Baselines" 3 and 4).

phi(p, l, tau) = [phi(tau); phi(p, tau); phi(l) (x) phi(tau)]:

* phi(tau): Isomap (Tenenbaum et al. 2000; scikit-learn) of the interpolated trajectory (the
  bundle's resampled ``T``, m waypoints x [gripper one-hot, translation, quaternion],
  standardised), ``D_TAU`` dimensions, fitted on the training library.
* phi(p, tau): a 10 x 10 x 10 voxel cube of 2.5 cm voxels around the part-frame origin (the
  coarse grid of the paper's pre-processing) where each voxel holds the count of occupancy by p
  (the coarse occupancy grid of ``P``; the bundle has no raw points) plus the count of tau's
  waypoints inside it; Isomap of that cube to ``D_PTAU`` dimensions (cubes are built as sparse
  matrices and densified in chunks).
* phi(l) (x) phi(tau): the tensor product of the bag of words and phi(tau). It is never
  materialised: the model keeps its weights as an (Nl x D_TAU) matrix W and scores
  ``l^T W phi(tau)``, which is the same inner product.

The latent SSVM adds phi(l, z) = phi(l) (x) [joint-type one-hot] and phi(p, tau, z)
(:func:`kinematic_features`).
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
import scipy.sparse as sp
from scipy.spatial.transform import Rotation
from sklearn.manifold import Isomap

from ml.baselines import occupancy
from ml.features import GRID_CELLS, VOXEL_SIZES_M, trajectory_vectors_from_fixed

D_TAU = 8
D_PTAU = 8
N_NEIGHBORS = 10
CUBE_VOXEL_M = VOXEL_SIZES_M[1]
CELLS = GRID_CELLS**3


def _fit_isomap(iso: Isomap, x: np.ndarray) -> np.ndarray:
    """Fit and transform; a disconnected neighbour graph is joined by scikit-learn (it warns
    that it does, and about editing a sparse matrix meanwhile; expected here)."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", category=sp.SparseEfficiencyWarning)
        warnings.filterwarnings("ignore", message="The number of connected components")
        return iso.fit_transform(x)


class TrajectoryEmbedding:
    """phi(tau): standardise the trajectory vectors, Isomap to ``D_TAU``, unit variance."""

    def __init__(self) -> None:
        self.iso: Isomap | None = None
        self.mean = np.zeros(1)
        self.scale = np.ones(1)
        self.out_scale = np.ones(1)

    def fit(self, T: np.ndarray) -> TrajectoryEmbedding:
        x = trajectory_vectors_from_fixed(T).astype(np.float64)
        self.mean, self.scale = x.mean(0), 1.0 / np.maximum(x.std(0), 1e-3)
        k = min(N_NEIGHBORS, len(x) - 1)
        self.iso = Isomap(n_neighbors=k, n_components=min(D_TAU, len(x) - 1))
        y = _fit_isomap(self.iso, (x - self.mean) * self.scale)
        self.out_scale = 1.0 / np.maximum(y.std(0), 1e-9)
        return self

    def transform(self, T: np.ndarray) -> np.ndarray:
        assert self.iso is not None
        x = (trajectory_vectors_from_fixed(T).astype(np.float64) - self.mean) * self.scale
        return self.iso.transform(x) * self.out_scale


def trajectory_cells(T: np.ndarray) -> list[np.ndarray]:
    """Flat coarse-cube voxel index of every waypoint inside the cube, per trajectory."""
    half = GRID_CELLS * CUBE_VOXEL_M / 2.0
    idx = np.floor((np.asarray(T)[:, :, 1:4] + half) / CUBE_VOXEL_M).astype(np.int64)
    inside = np.all((idx >= 0) & (idx < GRID_CELLS), axis=2)
    flat = (idx[..., 0] * GRID_CELLS + idx[..., 1]) * GRID_CELLS + idx[..., 2]
    return [flat[k][inside[k]] for k in range(len(flat))]


def part_cells(P: np.ndarray) -> list[np.ndarray]:
    """Occupied coarse voxels of each row of ``P`` (empty when ``P`` is not occupancy)."""
    P = np.asarray(P)
    if not occupancy.is_occupancy(P):
        return [np.zeros(0, dtype=np.int64) for _ in range(len(P))]
    return [np.flatnonzero(row[CELLS : 2 * CELLS] > 0.5) for row in P]


def cubes(pcells: list[np.ndarray], tcells: list[np.ndarray], pairs: np.ndarray) -> sp.csr_matrix:
    """Sparse (n_pairs, 1000) cubes of (part row, trajectory row) pairs: occupancy counts."""
    rows, cols = [], []
    for k, (i, j) in enumerate(pairs):
        c = np.concatenate([pcells[i], tcells[j]])
        rows.append(np.full(len(c), k))
        cols.append(c)
    r = np.concatenate(rows) if rows else np.zeros(0, np.int64)
    c = np.concatenate(cols) if cols else np.zeros(0, np.int64)
    m = sp.csr_matrix((np.ones(len(r)), (r, c)), shape=(len(pairs), CELLS))
    m.sum_duplicates()
    return m


class PartTrajectoryEmbedding:
    """phi(p, tau): Isomap of the sparse voxel cube, ``D_PTAU`` dims, unit variance."""

    def __init__(self) -> None:
        self.iso: Isomap | None = None
        self.out_scale = np.ones(1)

    def fit(self, cube: sp.csr_matrix) -> PartTrajectoryEmbedding:
        k = min(N_NEIGHBORS, cube.shape[0] - 1)
        self.iso = Isomap(n_neighbors=k, n_components=min(D_PTAU, cube.shape[0] - 1))
        y = _fit_isomap(self.iso, cube.toarray())
        self.out_scale = 1.0 / np.maximum(y.std(0), 1e-9)
        return self

    def transform(self, cube: sp.csr_matrix, *, chunk: int = 4000) -> np.ndarray:
        assert self.iso is not None
        out = [
            self.iso.transform(cube[s : s + chunk].toarray()) * self.out_scale
            for s in range(0, cube.shape[0], chunk)
        ]
        return np.concatenate(out) if out else np.zeros((0, len(self.out_scale)))


# ---- latent kinematic structure z (LSSVM + kinematic, after Sturm et al. 2011) ----------------
JOINT_TYPES = ("revolute", "prismatic", "fixed")
N_KIN = 8  # revolute: plane deviation, max angle, axis cosine; prismatic: cosine; fixed:
#            collision; then a one-hot of the joint type (a bias per type)
PLANE_PROXIMITY_M = 0.02
MIN_RADIUS_M = 0.02  # closer to the axis, a waypoint's angle about it is meaningless


def latent_candidates(P: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The hypotheses z of each task: (type (Z,), axis (Z, 3)) shared, centres (n, Z, 3).

    z = (joint type, joint centre, joint axis). The part frame is PCA-aligned (x the principal
    axis, -z gravity), so the candidate axes are its three axes; the candidate centres of a
    revolute joint are the part-frame origin and the centroid of the occupied voxels. ``fixed``
    has no axis. Z = 1 + 3 x 2 + 3 = 10 hypotheses.
    """
    eye = np.eye(3)
    types, axes, centre_kind = [2], [np.zeros(3)], [0]
    for a in range(3):
        for c in (0, 1):
            types.append(0)
            axes.append(eye[a])
            centre_kind.append(c)
    for a in range(3):
        types.append(1)
        axes.append(eye[a])
        centre_kind.append(0)
    P = np.asarray(P)
    centroids = np.zeros((len(P), 3))
    if occupancy.is_occupancy(P):
        for i, row in enumerate(P):
            centroids[i] = occupancy.points(row, max_points=10_000).mean(0)
    kinds = np.array(centre_kind)
    centres = np.where(kinds[None, :, None] == 1, centroids[:, None, :], 0.0)
    return np.array(types), np.array(axes), centres


def kinematic_features(
    T: np.ndarray,
    pcells: list[np.ndarray],
    task_rows: np.ndarray,
    demo_rows: np.ndarray,
    types: np.ndarray,
    axes: np.ndarray,
    centres: np.ndarray,
) -> np.ndarray:
    """phi(p, tau, z) for pairs (task_rows[k], demo_rows[k]) and every z: (n_pairs, Z, N_KIN).

    The interacting part of tau is its waypoints with the gripper closed or holding (the grasp);
    the uninteracting part the open ones.

    * Revolute block (only for revolute z): mean distance (cm) of the interacting waypoints from
      the plane of rotation (through the centre, normal to the axis); the largest angle (rad)
      about the axis, within 2 cm of that plane, swept either by the interacting waypoints'
      positions (those at least 2 cm from the axis) or by the gripper's own rotation about the
      axis (turning in place, as on a knob); the mean |cos| between the axes of tau's
      successive rotations and the axis.
    * Prismatic block: mean |cos| between the axis and the displacements of successive
      interacting waypoints.
    * Fixed block: the share of uninteracting waypoints inside an occupied voxel of p
      (collision with the background).
    * A one-hot of the joint type gives each type a bias.
    """

    traj = np.asarray(T)[demo_rows]  # (n, m, 8)
    n, m = traj.shape[:2]
    t = traj[:, :, 1:4]
    grasp = traj[:, :, 0] >= 1  # closed or holding
    n_grasp = np.maximum(grasp.sum(1), 1)
    rel = (
        (
            Rotation.from_quat(traj[:, 1:, 4:8].reshape(-1, 4))
            * Rotation.from_quat(traj[:, :-1, 4:8].reshape(-1, 4)).inv()
        )
        .as_rotvec()
        .reshape(n, m - 1, 3)
    )
    ang = np.linalg.norm(rel, axis=2)
    rot_axis = rel / np.maximum(ang, 1e-9)[..., None]
    rotating = (ang > np.deg2rad(1.0)) & grasp[:, 1:]
    disp = np.diff(t, axis=1)
    dlen = np.linalg.norm(disp, axis=2)
    moving = (dlen > 1e-4) & grasp[:, 1:] & grasp[:, :-1]
    disp_dir = disp / np.maximum(dlen, 1e-12)[..., None]
    # collision of the open-gripper waypoints with the part's coarse occupancy
    half = GRID_CELLS * CUBE_VOXEL_M / 2.0
    idx = np.floor((t + half) / CUBE_VOXEL_M).astype(np.int64)
    inside = np.all((idx >= 0) & (idx < GRID_CELLS), axis=2)
    flat = (idx[..., 0] * GRID_CELLS + idx[..., 1]) * GRID_CELLS + idx[..., 2]
    collide = np.zeros(n)
    open_ = ~grasp
    for k in range(n):
        cells = pcells[task_rows[k]]
        if len(cells) and open_[k].any():
            hit = np.isin(flat[k], cells) & inside[k] & open_[k]
            collide[k] = hit.sum() / open_[k].sum()
    Z = len(types)
    out = np.zeros((n, Z, N_KIN))
    for z in range(Z):
        a = axes[z]
        if types[z] == 0:  # revolute
            c = centres[task_rows, z]  # (n, 3)
            rel_t = t - c[:, None, :]
            off = rel_t @ a  # (n, m) signed distance from the plane
            dev = (np.abs(off) * grasp).sum(1) / n_grasp
            inplane = rel_t - off[..., None] * a
            u = np.cross(a, np.eye(3)[np.argmin(np.abs(a))])
            u /= np.linalg.norm(u)
            v = np.cross(a, u)
            theta = np.unwrap(np.arctan2(inplane @ v, inplane @ u), axis=1)
            radius = np.linalg.norm(inplane, axis=2)
            near = grasp & (np.abs(off) < PLANE_PROXIMITY_M) & (radius > MIN_RADIUS_M)
            hi = np.where(near, theta, -np.inf).max(axis=1)
            lo = np.where(near, theta, np.inf).min(axis=1)
            swept = np.where(near.any(axis=1), hi - lo, 0.0)
            # the gripper may also turn in place (a knob): its rotation about the axis
            turned = np.abs(
                ((rel @ a) * (rotating & (np.abs(off[:, 1:]) < PLANE_PROXIMITY_M))).sum(1)
            )
            sweep = np.maximum(swept, turned)
            cos = np.abs(rot_axis @ a)
            axis_cos = (cos * rotating).sum(1) / np.maximum(rotating.sum(1), 1)
            out[:, z, 0] = dev * 100.0
            out[:, z, 1] = sweep
            out[:, z, 2] = axis_cos
        elif types[z] == 1:  # prismatic
            cos = np.abs(disp_dir @ a)
            out[:, z, 3] = (cos * moving).sum(1) / np.maximum(moving.sum(1), 1)
        else:  # fixed
            out[:, z, 4] = collide
        out[:, z, 5 + types[z]] = 1.0
    return out


def bundle_arrays(bundle: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(P, L, T) of a bundle as float arrays."""
    return (
        np.asarray(bundle.P, dtype=np.float32),
        np.asarray(bundle.L, dtype=np.float64),
        np.asarray(bundle.T, dtype=np.float64),
    )
