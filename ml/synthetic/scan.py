"""A point cloud "captured" from a mesh the way a Kinect Fusion scan looks (paper "Robobarista
Dataset": RGB-D frames stitched with Kinect Fusion, "very noisy compared to the RGB images").

:func:`capture` samples the surface uniformly by area with trimesh, then degrades it:

* one-sided occlusion: only surfaces facing one of the camera positions (spread over the front
  hemisphere and from above) are seen; the back of a part and the faces against the body are
  missing;
* uneven density: a smooth random field over space keeps 35-100 % of the points;
* missing patches: a few balls of points are cut out (sensor failures), up to 6 cm across
  on a body and a sizeable share of a small part, more on glossy material (chrome, glass);
* millimetre noise: isotropic jitter plus extra depth noise along the viewing direction, and a
  few stray points (flying pixels) centimetres away;
* colour: the material's colour shaded by a light from above-front, with per-point noise.

Everything draws from the given ``numpy.random.Generator``, so a seed fixes the cloud.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from ml.dataset import Cloud
from ml.synthetic.geometry import unit


@dataclass(frozen=True)
class ScanConfig:
    """Degradation strengths (metres; fractions in 0..1)."""

    jitter: float = 0.0015  # isotropic noise (std, m)
    depth_noise: float = 0.002  # extra noise along the view direction (std, m)
    min_keep: float = 0.35  # lowest keep probability of the density field
    patches: float = 1.2  # mean number of missing patches per capture
    patch_radius: tuple[float, float] = (0.06, 0.18)  # as a fraction of the mesh's diagonal
    max_patch: float = 0.06  # largest hole radius (m)
    outliers: float = 0.004  # fraction of stray points
    facing: float = 0.05  # cos threshold for a surface to be seen by a camera


DEFAULT_SCAN = ScanConfig()


def camera_directions(front: np.ndarray) -> np.ndarray:
    """Unit viewing directions ``(5, 3)`` (camera -> object) of a capture of an object whose
    front faces ``front`` (world, horizontal): straight on, left, right, and two from above."""
    f = unit(np.asarray(front, dtype=np.float64))
    up = np.array([0.0, 0.0, 1.0])
    side = unit(np.cross(up, f))
    views = [-f, -f + 0.8 * side, -f - 0.8 * side, -f - 1.2 * up, -0.3 * f - up]
    return np.stack([unit(v) for v in views])


def capture(
    mesh: trimesh.Trimesh,
    n_points: int,
    color: np.ndarray,
    views: np.ndarray,
    rng: np.random.Generator,
    *,
    glossy: bool = False,
    config: ScanConfig = DEFAULT_SCAN,
) -> Cloud:
    """Scan ``mesh`` (world coordinates) into about ``n_points`` degraded coloured points.

    ``color (3,)`` is the material colour in 0..1; ``views (k, 3)`` are unit camera viewing
    directions. Returns at least 20 points whatever the degradation removed (the densest
    surviving region is kept then).
    """
    n_points = max(int(n_points), 20)
    size = float(np.linalg.norm(mesh.extents))
    # Smooth density field: a sum of two random plane waves over space; missing patches.
    k1, k2 = rng.normal(size=(2, 3)) * (6.0 / max(size, 0.05))
    ph1, ph2 = rng.uniform(0, 2 * np.pi, size=2)
    # Holes scale with the part but stay below max_patch; a big body gets more of them.
    many = float(np.clip(mesh.area / 0.2, 1.0, 6.0))
    n_patches = rng.poisson(config.patches * many * (1.5 if glossy else 1.0))
    patch_radius = np.minimum(
        size * rng.uniform(*config.patch_radius, size=n_patches), config.max_patch
    )
    # Patch centres: points on the surface, fixed before sampling so every round agrees.
    centres, _ = trimesh.sample.sample_surface(
        mesh, max(n_patches, 1), seed=int(rng.integers(2**31))
    )
    centres = centres[:n_patches]
    chunks: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    fallback: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
    kept = 0
    rate = 0.6  # expected surviving fraction, updated after each round
    # Faces no camera sees are not sampled at all (their points would all be dropped).
    facing = np.einsum("ij,kj->ik", mesh.face_normals, -views).max(axis=1) > config.facing
    weight = mesh.area_faces * facing if facing.any() else mesh.area_faces
    for _ in range(4):  # sample more surface until enough points survive
        count = int((n_points - kept) / rate * 1.15) + 64
        pts, faces = trimesh.sample.sample_surface(
            mesh, count, face_weight=weight, seed=int(rng.integers(2**31))
        )
        normals = mesh.face_normals[faces]
        seen = np.einsum("ij,kj->ik", normals, -views)  # (n, k): cos(normal, camera)
        if fallback is None:
            fallback = (pts, normals, seen)
        keep = seen.max(axis=1) > config.facing
        field = 0.5 + 0.25 * np.sin(np.einsum("ij,j->i", pts, k1) + ph1)
        field += 0.25 * np.sin(np.einsum("ij,j->i", pts, k2) + ph2)
        keep &= rng.random(len(pts)) < config.min_keep + (1 - config.min_keep) * field
        for centre, radius in zip(centres, patch_radius, strict=True):
            d = pts - centre
            keep &= np.einsum("ij,ij->i", d, d) > radius * radius
        chunks.append((pts[keep], normals[keep], seen[keep]))
        kept += int(keep.sum())
        rate = max(float(keep.mean()), 0.05)
        if kept >= n_points:
            break
    if kept < 20 and fallback is not None:  # degradation removed nearly everything
        chunks = [fallback]
    pts = np.concatenate([c[0] for c in chunks])
    normals = np.concatenate([c[1] for c in chunks])
    seen = np.concatenate([c[2] for c in chunks])
    if len(pts) > n_points:
        idx = np.sort(rng.choice(len(pts), size=n_points, replace=False))
        pts, normals, seen = pts[idx], normals[idx], seen[idx]
    best_view = views[np.argmax(seen, axis=1)]
    noisy = pts + rng.normal(0.0, config.jitter, size=pts.shape)
    noisy += best_view * rng.normal(0.0, config.depth_noise, size=(len(pts), 1))
    n_out = rng.binomial(len(pts), config.outliers)
    if n_out:
        which = rng.choice(len(pts), size=n_out, replace=False)
        noisy[which] += rng.normal(0.0, 0.02, size=(n_out, 3))
    light = unit(np.array([0.3, -0.5, 1.0]))
    shade = 0.55 + 0.45 * np.clip(np.einsum("ij,j->i", normals, light), 0.0, 1.0)
    rgb = np.asarray(color)[None, :] * shade[:, None] * 255.0
    rgb += rng.normal(0.0, 9.0, size=rgb.shape)
    if glossy:  # specular highlights
        glint = rng.random(len(pts)) < 0.05
        rgb[glint] = 235.0
    # (einsum rather than @ above: these products are too small to gain from BLAS threads,
    # which only contend on a busy machine.)
    return Cloud(noisy.astype(np.float32), np.clip(np.rint(rgb), 0, 255).astype(np.uint8))
