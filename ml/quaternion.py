"""Unit-quaternion helpers in the contract's x-y-z-w order (ROS; DESIGN.md "Trajectory array").

Rotation algebra (products, inverses, matrices) is delegated to ``scipy.spatial.transform``.
Slerp is written out because its result must be reproducible bit-for-bit-ish (1e-9) by the
browser editor (tests/vectors/interpolation.json): scipy's ``Slerp`` does not promise which of
``q`` / ``-q`` it returns, whereas the formula here always stays on ``q0``'s hemisphere.
Paper: "Smooth Trajectory" (Slerp, Shoemake 1985) and "Loss Function for Manipulation
Trajectory" (angle difference d_R).

Shapes: a quaternion is ``(4,)``; batched functions take ``(..., 4)``. Angles are radians.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

#: Norm below which a quaternion is rejected as zero-length (cannot be normalised).
MIN_NORM = 1e-9
#: Below this angle (rad) between the two inputs, slerp falls back to normalised lerp; the
#: difference between the two is O(theta^3), far below 1e-15 at this size.
SLERP_LERP_BELOW = 1e-6


def normalized(q: np.ndarray, *, name: str = "quaternion") -> np.ndarray:
    """Return ``q`` (``(..., 4)``) as float64 unit quaternions; ValueError if any is unusable.

    Rejects a wrong last dimension, non-finite numbers and zero-length quaternions, with a
    message naming ``name`` and the first offending index.
    """
    arr = np.asarray(q, dtype=np.float64)
    if arr.ndim == 0 or arr.shape[-1] != 4:
        raise ValueError(f"{name}: expected shape (..., 4), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise ValueError(f"{name}: non-finite value at index {tuple(int(i) for i in bad)}")
    norms = np.linalg.norm(arr, axis=-1, keepdims=True)
    if np.any(norms < MIN_NORM):
        bad = np.argwhere(norms[..., 0] < MIN_NORM)[0]
        raise ValueError(f"{name}: zero-length quaternion at index {tuple(int(i) for i in bad)}")
    out: np.ndarray = arr / norms
    return out


def angle(qa: np.ndarray, qb: np.ndarray) -> np.ndarray:
    """Angle (rad, in [0, pi]) of the relative rotation between unit quaternions.

    ``2 * acos(|qa . qb|)``: the sign of either input does not matter (q and -q are the same
    rotation). Inputs must already be unit length; broadcasting over ``(..., 4)``.
    """
    dot = np.abs(np.sum(np.asarray(qa) * np.asarray(qb), axis=-1))
    out: np.ndarray = 2.0 * np.arccos(np.minimum(dot, 1.0))
    return out


def slerp(q0: np.ndarray, q1: np.ndarray, s: float) -> np.ndarray:
    """Spherical linear interpolation along the shortest arc, ``s`` in [0, 1].

    If ``q0 . q1 < 0`` the second quaternion is negated first (shortest arc); the result lies
    on ``q0``'s hemisphere and is unit length. ``s = 0`` gives ``q0`` and ``s = 1`` gives the
    sign-aligned ``q1``. Inputs are unit ``(4,)`` quaternions.
    """
    a = np.asarray(q0, dtype=np.float64)
    b = np.asarray(q1, dtype=np.float64)
    # Summed left to right, as the browser does, so that the sign test agrees exactly.
    dot = float(a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3])
    if dot < 0.0:
        b = -b
        dot = -dot
    theta = np.arccos(min(dot, 1.0))
    if theta < SLERP_LERP_BELOW:
        out = (1.0 - s) * a + s * b
    else:
        sin_t = np.sin(theta)
        out = (np.sin((1.0 - s) * theta) / sin_t) * a + (np.sin(s * theta) / sin_t) * b
    return out / np.linalg.norm(out)


def multiply(qa: np.ndarray, qb: np.ndarray) -> np.ndarray:
    """Hamilton product ``qa * qb`` (apply ``qb`` first, then ``qa``), ``(..., 4)``."""
    out: np.ndarray = (Rotation.from_quat(qa) * Rotation.from_quat(qb)).as_quat()
    return out


def inverse(q: np.ndarray) -> np.ndarray:
    """Inverse (conjugate) of unit quaternions ``(..., 4)``."""
    out: np.ndarray = Rotation.from_quat(q).inv().as_quat()
    return out


def to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` of unit quaternions ``(..., 4)``."""
    out: np.ndarray = Rotation.from_quat(q).as_matrix()
    return out


def from_matrix(rotation: np.ndarray) -> np.ndarray:
    """Canonical quaternion (w >= 0, scipy's rule) of rotation matrices ``(..., 3, 3)``."""
    out: np.ndarray = Rotation.from_matrix(rotation).as_quat(canonical=True)
    return out
