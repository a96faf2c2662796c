"""Expert and crowd-style trajectories for one task, built in the world and then expressed in
the part frame (paper "Trajectory Representation" and "Direct manipulation trajectory
transfer").

A :class:`Task` is a part's joint, grasp and one action, all in world coordinates. :func:`build`
turns a task and a :class:`Style` (how a particular demonstrator does it) into a waypoint array
``(m, 8)`` ``[g, tx, ty, tz, qx, qy, qz, qw]`` in the world; the generator converts it with
``ml.trajectory.to_part``. The expert uses :data:`EXPERT`; crowd demonstrations draw a jittered
style (different pre-grasp distances, numbers of waypoints along the joint, dwell waypoints) and
the noisy ones change it in the ways crowds go wrong (ml/synthetic/crowd.py).

Gripper programs (the waypoint sequences; g: 0 open, 1 closed, 2 holding):

* ``grasp``: pre-grasp (open) -> at the part (open) -> close (closed) -> k waypoints along the
  joint with the gripper carried rigidly by the part (closed) -> release (open) -> retreat.
* ``push``: pre-push (open) -> close into a fist (closed) -> contact -> k waypoints pressing
  along the joint (closed) -> back to contact (closed) -> retreat (open).
* ``hold``: holding a cup: start in front (holding) -> near -> under the spout -> stay -> back.

The gripper frame: x from wrist to fingertips (the approach direction), y the direction the
fingers close along, z = x × y.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.spatial.transform import Rotation

from ml.synthetic.geometry import (
    Joint,
    gripper_rotation,
    matrix_quaternions,
    multiply_quaternions,
    rotation_about,
    rotvec_quaternions,
    unit,
)
from ml.synthetic.shapes import GRASP, HOLD, PUSH

OPEN, CLOSED, HOLDING = 0.0, 1.0, 2.0


@dataclass(frozen=True)
class Task:
    """One instruction's physical task in world coordinates."""

    program: str  # grasp | push | hold
    joint: Joint
    amount: float  # signed joint motion of the correct demonstration (rad or m)
    point: np.ndarray  # grasp / contact point, or the cup position for hold
    approach: np.ndarray  # unit
    fingers: np.ndarray  # unit
    up: np.ndarray  # world up (0, 0, 1)
    side: np.ndarray  # unit vector along the part's face, perpendicular to approach


@dataclass(frozen=True)
class Style:
    """How one demonstrator performs a task (all lengths in metres)."""

    pre: float = 0.1  # pre-grasp distance along the approach
    retreat: float = 0.1  # retreat distance; 0 = no retreat waypoint
    steps: int = 3  # waypoints along the joint motion
    amount_scale: float = 1.0  # fraction of the correct joint motion
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)  # grasp point offset (world)
    tilt: tuple[float, float, float] = (0.0, 0.0, 0.0)  # rotation vector of the hand (rad)
    close_on_arrival: bool = False  # skip the open waypoint at the part
    dwell: int = -1  # index of a waypoint to repeat (-1: none)
    jitter_t: float = 0.0  # per-waypoint translation noise (std, m)
    jitter_r: float = 0.0  # per-waypoint rotation noise (std, rad)
    wrong_axis: bool = False  # move about / along a perpendicular axis
    never_close: bool = False  # gripper stays open throughout


EXPERT = Style()


class _Rows:
    """Waypoints collected as (g, position, rotation matrix); quaternions made in one batch."""

    def __init__(self) -> None:
        self.g: list[float] = []
        self.p: list[np.ndarray] = []
        self.r: list[np.ndarray] = []

    def add(self, g: float, p: np.ndarray, r: np.ndarray) -> None:
        self.g.append(g)
        self.p.append(np.asarray(p, dtype=np.float64))
        self.r.append(r)

    def array(self) -> np.ndarray:
        q = matrix_quaternions(np.stack(self.r))
        return np.column_stack([np.asarray(self.g), np.stack(self.p), q])


def _wrong_joint(task: Task) -> Joint:
    j = task.joint
    if j.kind == "fixed":
        return j
    cross = np.cross(j.axis, task.approach)
    axis = unit(cross) if np.linalg.norm(cross) > 1e-3 else unit(np.cross(j.axis, task.side))
    return replace(j, axis=axis)


def build(task: Task, style: Style, rng: np.random.Generator | None = None) -> np.ndarray:
    """World-frame trajectory ``(m, 8)`` of ``task`` performed in ``style``."""
    rot = gripper_rotation(task.approach, task.fingers)
    if any(style.tilt):
        rot = rotation_about(np.asarray(style.tilt), float(np.linalg.norm(style.tilt))) @ rot
    point = task.point + np.asarray(style.offset)
    a = unit(rot[:, 0])
    joint = _wrong_joint(task) if style.wrong_axis else task.joint
    amount = task.amount * style.amount_scale
    rows = _Rows()
    if task.program == HOLD:
        start = point - a * (style.pre + 0.15) - task.up * 0.03
        rows.add(HOLDING, start, rot)
        rows.add(HOLDING, point - a * style.pre * 0.6, rot)
        rows.add(HOLDING, point, rot)
        rows.add(HOLDING, point + task.up * 0.002, rot)  # wait while it fills
        if style.retreat > 0:
            rows.add(HOLDING, point - a * (style.retreat + 0.1), rot)
    else:
        grip = CLOSED
        rows.add(OPEN, point - a * style.pre, rot)
        if task.program == PUSH:
            rows.add(grip, point - a * style.pre, rot)
            rows.add(grip, point, rot)
        else:
            if not style.close_on_arrival:
                rows.add(OPEN, point, rot)
            rows.add(grip, point, rot)
        p, r = point, rot
        for k in range(1, max(style.steps, 1) + 1):
            p, r = joint.move(amount * k / max(style.steps, 1), point, rot)
            rows.add(grip, p, r)
        if task.program == PUSH:
            rows.add(grip, point, rot)
            p, r = point, rot
        else:
            rows.add(OPEN, p, r)
        if style.retreat > 0:
            rows.add(OPEN, p - unit(r[:, 0]) * style.retreat, r)
    traj = rows.array()
    if 0 <= style.dwell < len(traj):
        traj = np.insert(traj, style.dwell, traj[style.dwell], axis=0)
    if style.never_close:
        traj[:, 0] = OPEN
    if rng is not None and (style.jitter_t > 0 or style.jitter_r > 0):
        traj = _jitter(traj, style.jitter_t, style.jitter_r, rng)
    return traj


def _jitter(traj: np.ndarray, sd_t: float, sd_r: float, rng: np.random.Generator) -> np.ndarray:
    out = traj.copy()
    out[:, 1:4] += rng.normal(0.0, sd_t, size=(len(traj), 3))
    turn = rotvec_quaternions(rng.normal(0.0, sd_r, size=(len(traj), 3)))
    q = multiply_quaternions(turn, traj[:, 4:8])
    out[:, 4:8] = q / np.linalg.norm(q, axis=1, keepdims=True)
    return out


def random_waypoints(
    centre: np.ndarray, rng: np.random.Generator, *, spread: float = 0.15
) -> np.ndarray:
    """3 to 8 waypoints anywhere within ``spread`` m of ``centre``, random orientation and
    gripper state: a demonstrator who clicked around without a plan."""
    m = int(rng.integers(3, 9))
    t = centre + rng.uniform(-spread, spread, size=(m, 3))
    q = Rotation.random(m, random_state=int(rng.integers(2**31))).as_quat(canonical=True)
    g = rng.choice([OPEN, CLOSED], size=m).astype(np.float64)
    return np.column_stack([g, t, q])


__all__ = ["EXPERT", "GRASP", "HOLD", "PUSH", "Style", "Task", "build", "random_waypoints"]
