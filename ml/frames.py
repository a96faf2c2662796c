"""The part frame: where a part's trajectories are expressed (paper "Direct manipulation
trajectory transfer / Our Solution": -z along gravity, x along the part's principal axis, PCA).

Construction of :func:`part_frame` for a cloud ``points (n, 3)`` (metres, world frame):

* **z** is opposite to ``gravity`` (default world ``(0, 0, -1)``, so z is world up).
* **origin** is a robust centre: start at the centroid, then twice keep only the points within
  ``OUTLIER_FACTOR`` (3) times the median distance to the current centre and take their
  mean. Stray scan points far from the part do not drag it; for any convex, evenly sampled
  part nothing is trimmed (the farthest point of a uniform rod is 2x the median distance), so
  it equals the centroid. It moves rigidly with the cloud (rotation and translation
  equivariant), unlike a coordinate-wise median.
* **x** is the principal axis (largest-variance eigenvector) of the points, relative to the
  origin, projected onto the horizontal plane (the plane normal to z).
* **sign of x**: x points along the world "heading" ``h`` (world x projected onto the
  horizontal plane; world y if x is vertical): ``x . h > 0``; if ``x . h`` is zero (|.| <
  1e-12), ``x . (z x h) > 0``. Deterministic and stable under small noise.
* **y = z x x**, so ``[x, y, z]`` is right-handed.

Fallbacks (x = h, i.e. the frame keeps the world heading) when the principal axis is not
defined by the data:

* fewer than 2 distinct points in horizontal projection: one point, or all points on one
  vertical line (collinear vertical points, an ideal vertical rod);
* a **vertical rod**: horizontal spread (std along the principal axis) below
  ``ROD_RATIO`` (5 %) of the vertical spread;
* a **sphere-like blob** (or disc, vertical cylinder, round knob): horizontal projection
  nearly isotropic, ``(l1 - l2) / (l1 + l2) < ISOTROPY`` (0.1) for the eigenvalues
  ``l1 >= l2`` of the horizontal covariance;
* a horizontal spread below ``MIN_SPREAD`` (1e-6 m) in absolute terms.

Two points and collinear non-vertical points need no fallback: their horizontal projection is
a line and x follows it. An empty cloud, non-finite coordinates or a zero gravity vector are
ValueErrors. The result never contains NaN.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ml import quaternion

OUTLIER_FACTOR = 3.0
ISOTROPY = 0.1
ROD_RATIO = 0.05
MIN_SPREAD = 1e-6


@dataclass(frozen=True)
class PartFrame:
    """A part frame in the world: ``p_world = rotation @ p_part + origin``.

    ``origin (3,)`` metres; ``rotation (3, 3)`` whose columns are the x, y, z axes in world
    coordinates; ``fallback`` names the rule used for x (``None`` when PCA decided it).
    """

    origin: np.ndarray
    rotation: np.ndarray
    fallback: str | None = None

    @property
    def q(self) -> np.ndarray:
        """The rotation as a canonical unit quaternion ``(4,)`` x-y-z-w (w >= 0)."""
        return quaternion.from_matrix(self.rotation)


def _unit(v: np.ndarray) -> np.ndarray:
    out: np.ndarray = v / np.linalg.norm(v)
    return out


def robust_origin(points: np.ndarray) -> np.ndarray:
    """Trimmed centroid (see the module docstring) of ``points (n, 3)``, n >= 1."""
    centre: np.ndarray = points.mean(axis=0)
    for _ in range(2):
        dist = np.linalg.norm(points - centre, axis=1)
        keep = dist <= OUTLIER_FACTOR * np.median(dist)
        if keep.any():
            centre = points[keep].mean(axis=0)
    return centre


def part_frame(points: Any, *, gravity: Any = (0.0, 0.0, -1.0)) -> PartFrame:
    """The part frame of a part cloud ``points (n, 3)`` (world metres); see module docstring."""
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"part_frame: points must have shape (n, 3), got {pts.shape}")
    if len(pts) == 0:
        raise ValueError("part_frame: the cloud has no points")
    if not np.all(np.isfinite(pts)):
        raise ValueError("part_frame: points contain non-finite coordinates")
    grav = np.asarray(gravity, dtype=np.float64)
    if grav.shape != (3,) or not np.all(np.isfinite(grav)) or np.linalg.norm(grav) < 1e-12:
        raise ValueError(f"part_frame: gravity must be a non-zero 3-vector, got {gravity!r}")

    z = _unit(-grav)
    # World heading h: world x (or y when x is nearly vertical) projected onto the horizontal.
    ref = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    h = _unit(ref - (ref @ z) * z)
    h2 = np.cross(z, h)

    origin = robust_origin(pts)
    rel = pts - origin
    uv = np.stack([rel @ h, rel @ h2], axis=1)  # horizontal coordinates (n, 2)
    cov = uv.T @ uv / len(pts)
    evals, evecs = np.linalg.eigh(cov)  # ascending
    l2, l1 = max(float(evals[0]), 0.0), max(float(evals[1]), 0.0)
    vertical_std = float(np.sqrt(np.mean((rel @ z) ** 2)))

    fallback: str | None = None
    if np.sqrt(l1) < MIN_SPREAD:
        fallback = "no horizontal extent"
    elif np.sqrt(l1) < ROD_RATIO * vertical_std:
        fallback = "vertical rod"
    elif (l1 - l2) / (l1 + l2) < ISOTROPY:
        fallback = "isotropic"

    if fallback is None:
        u, v = evecs[:, 1]
        x = _unit(u * h + v * h2)
        along, across = float(x @ h), float(x @ h2)
        if along < -1e-12 or (abs(along) <= 1e-12 and across < 0.0):
            x = -x
    else:
        x = h
    y = np.cross(z, x)
    return PartFrame(origin=origin, rotation=np.stack([x, y, z], axis=1), fallback=fallback)
