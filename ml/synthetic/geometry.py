"""Rigid transforms and joints for the synthetic generator (metres, radians, world z up).

A :class:`Pose` maps local coordinates to its parent: ``p_parent = R @ p_local + t``. A
:class:`Joint` is how a part moves (the articulation record of docs/dataset-format.md); its
:meth:`Joint.move` carries a point and an orientation with the part, which is how the expert and
crowd trajectories follow a knob's twist or a door's swing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def unit(v: np.ndarray) -> np.ndarray:
    """``v / |v|`` for a non-zero ``(3,)`` vector."""
    arr = np.asarray(v, dtype=np.float64)
    out: np.ndarray = arr / np.linalg.norm(arr)
    return out


def rotation_about(axis: np.ndarray, angle: float) -> np.ndarray:
    """``(3, 3)`` rotation by ``angle`` rad about ``axis`` (right-hand rule; Rodrigues)."""
    x, y, z = unit(axis)
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    out: np.ndarray = np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)
    return out


def rotvec_quaternions(rotvec: np.ndarray) -> np.ndarray:
    """Rotation vectors ``(n, 3)`` (axis * angle, rad) -> x-y-z-w quaternions ``(n, 4)``."""
    angle = np.linalg.norm(rotvec, axis=1, keepdims=True)
    half = 0.5 * angle
    # sin(half)/angle, with its limit 1/2 at zero
    scale = np.where(angle > 1e-12, np.sin(half) / np.maximum(angle, 1e-300), 0.5)
    return np.concatenate([rotvec * scale, np.cos(half)], axis=1)


def multiply_quaternions(qa: np.ndarray, qb: np.ndarray) -> np.ndarray:
    """Hamilton products ``qa * qb`` of x-y-z-w quaternions ``(n, 4)``."""
    ax, ay, az, aw = qa.T
    bx, by, bz, bw = qb.T
    return np.stack(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ],
        axis=1,
    )


def matrix_quaternions(rotations: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(n, 3, 3)`` -> unit x-y-z-w quaternions ``(n, 4)`` with w >= 0.

    Shepperd's method: of the four candidate formulas the one with the largest denominator
    is used for each matrix, so the result is accurate for every rotation."""
    r = np.asarray(rotations, dtype=np.float64)
    m00, m11, m22 = r[:, 0, 0], r[:, 1, 1], r[:, 2, 2]
    trace = m00 + m11 + m22
    cand = np.stack([trace, m00, m11, m22], axis=1)
    pick = np.argmax(cand, axis=1)
    q = np.empty((len(r), 4))
    for k in range(4):
        sel = pick == k
        if not sel.any():
            continue
        m = r[sel]
        if k == 0:
            s = 2.0 * np.sqrt(1.0 + trace[sel])
            q[sel] = np.stack(
                [
                    (m[:, 2, 1] - m[:, 1, 2]) / s,
                    (m[:, 0, 2] - m[:, 2, 0]) / s,
                    (m[:, 1, 0] - m[:, 0, 1]) / s,
                    0.25 * s,
                ],
                axis=1,
            )
        elif k == 1:
            s = 2.0 * np.sqrt(1.0 + m[:, 0, 0] - m[:, 1, 1] - m[:, 2, 2])
            q[sel] = np.stack(
                [
                    0.25 * s,
                    (m[:, 0, 1] + m[:, 1, 0]) / s,
                    (m[:, 0, 2] + m[:, 2, 0]) / s,
                    (m[:, 2, 1] - m[:, 1, 2]) / s,
                ],
                axis=1,
            )
        elif k == 2:
            s = 2.0 * np.sqrt(1.0 + m[:, 1, 1] - m[:, 0, 0] - m[:, 2, 2])
            q[sel] = np.stack(
                [
                    (m[:, 0, 1] + m[:, 1, 0]) / s,
                    0.25 * s,
                    (m[:, 1, 2] + m[:, 2, 1]) / s,
                    (m[:, 0, 2] - m[:, 2, 0]) / s,
                ],
                axis=1,
            )
        else:
            s = 2.0 * np.sqrt(1.0 + m[:, 2, 2] - m[:, 0, 0] - m[:, 1, 1])
            q[sel] = np.stack(
                [
                    (m[:, 0, 2] + m[:, 2, 0]) / s,
                    (m[:, 1, 2] + m[:, 2, 1]) / s,
                    0.25 * s,
                    (m[:, 1, 0] - m[:, 0, 1]) / s,
                ],
                axis=1,
            )
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q[q[:, 3] < 0] *= -1.0
    return q


def rot_z(angle: float) -> np.ndarray:
    return rotation_about(np.array([0.0, 0.0, 1.0]), angle)


def perpendicular(v: np.ndarray) -> np.ndarray:
    """Some unit vector perpendicular to ``v``."""
    v = unit(v)
    ref = np.array([0.0, 0.0, 1.0]) if abs(v[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    return unit(np.cross(v, ref))


@dataclass(frozen=True)
class Pose:
    """Rigid transform ``p_parent = R @ p + t``; ``R (3, 3)``, ``t (3,)``."""

    R: np.ndarray
    t: np.ndarray

    @staticmethod
    def identity() -> Pose:
        return Pose(np.eye(3), np.zeros(3))

    def point(self, p: np.ndarray) -> np.ndarray:
        """Transform points ``(..., 3)``."""
        out: np.ndarray = np.asarray(p) @ self.R.T + self.t
        return out

    def vector(self, v: np.ndarray) -> np.ndarray:
        """Rotate directions ``(..., 3)``."""
        out: np.ndarray = np.asarray(v) @ self.R.T
        return out

    def then(self, parent: Pose) -> Pose:
        """This pose expressed in ``parent``'s parent: ``parent ∘ self``."""
        return Pose(parent.R @ self.R, parent.R @ self.t + parent.t)

    def matrix(self) -> np.ndarray:
        m = np.eye(4)
        m[:3, :3], m[:3, 3] = self.R, self.t
        return m


@dataclass(frozen=True)
class Joint:
    """A part's joint: ``kind`` revolute | prismatic | fixed, unit ``axis``, a point ``origin``
    on the axis, and ``limits`` (lo, hi) in rad or m measured from the pose in the scan."""

    kind: str
    axis: np.ndarray
    origin: np.ndarray
    limits: tuple[float, float]

    def move(
        self, amount: float, point: np.ndarray, rotation: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Carry a rigidly attached ``point (3,)`` and ``rotation (3, 3)`` by ``amount``."""
        if self.kind == "revolute":
            r = rotation_about(self.axis, amount)
            return r @ (point - self.origin) + self.origin, r @ rotation
        if self.kind == "prismatic":
            return point + self.axis * amount, rotation
        return point.copy(), rotation.copy()

    def transformed(self, pose: Pose) -> Joint:
        """The same joint expressed in ``pose``'s parent frame."""
        return Joint(self.kind, unit(pose.vector(self.axis)), pose.point(self.origin), self.limits)


def gripper_rotation(approach: np.ndarray, fingers: np.ndarray) -> np.ndarray:
    """Gripper orientation ``(3, 3)``: columns x = approach (wrist -> fingertips, PR2-style),
    y = the direction the fingers close along (made perpendicular to x), z = x × y."""
    x = unit(approach)
    y = np.asarray(fingers, dtype=np.float64) - (np.asarray(fingers) @ x) * x
    if np.linalg.norm(y) < 1e-6:
        y = perpendicular(x)
    y = unit(y)
    return np.stack([x, y, np.cross(x, y)], axis=1)
