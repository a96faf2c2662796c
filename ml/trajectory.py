"""Manipulation trajectories as ``(m, 8)`` arrays: validation, smoothing, resampling, frames.

Layout (DESIGN.md "Trajectory array", paper "Problem Formulation / Trajectory Representation"):
one row per waypoint, ``[g, tx, ty, tz, qx, qy, qz, qw]`` with ``g`` in {0 open, 1 closed,
2 holding}, translation in metres and a unit quaternion in x-y-z-w order, all in the part frame.

Smoothing follows "Smooth Trajectory": translation is linearly interpolated and rotation is
slerped (shortest arc), with as many steps between two waypoints as the larger of
``distance / 1 cm`` and ``angle / 5 degrees`` (rounded up). A gripper change is never
interpolated across: the two waypoints around it are kept as they are. Resampling to a fixed
length ("Data Pre-processing") keeps the sequence of gripper states.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ml import quaternion

OPEN, CLOSED, HOLDING = 0, 1, 2
GRIPPER_NAMES = ("open", "closed", "holding")
#: Steps are ``ceil(x - STEP_EPS)`` so that a distance of exactly k steps (up to rounding
#: noise, e.g. 0.03 / 0.01 = 3.0000000000000004) gives k steps in every language.
STEP_EPS = 1e-9


def validate(traj: Any, *, name: str = "trajectory") -> np.ndarray:
    """Check a trajectory and return a float64 ``(m, 8)`` copy with unit quaternions.

    Raises ValueError naming ``name`` when: not 2-D with 8 columns, no waypoint, a non-finite
    number, a gripper code other than 0/1/2, or a zero-length quaternion.
    """
    try:
        arr = np.array(traj, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: not a numeric array ({exc})") from None
    if arr.ndim != 2 or arr.shape[1] != 8:
        raise ValueError(f"{name}: expected shape (m, 8), got {arr.shape}")
    if arr.shape[0] == 0:
        raise ValueError(f"{name}: has no waypoints")
    finite = np.isfinite(arr)
    if not finite.all():
        row, col = (int(i) for i in np.argwhere(~finite)[0])
        raise ValueError(f"{name}: non-finite value at waypoint {row}, column {col}")
    g = arr[:, 0]
    bad = ~np.isin(g, (OPEN, CLOSED, HOLDING))
    if bad.any():
        row = int(np.argmax(bad))
        raise ValueError(
            f"{name}: unknown gripper code {g[row]!r} at waypoint {row} (expected 0, 1 or 2)"
        )
    arr[:, 4:8] = quaternion.normalized(arr[:, 4:8], name=f"{name} rotation")
    return arr


def from_named(waypoints: Sequence[dict[str, Any]], *, name: str = "waypoints") -> np.ndarray:
    """Convert the API's ``[{"gripper": "open", "t": [x,y,z], "q": [x,y,z,w]}, ...]`` to (m, 8)."""
    rows = []
    for i, wp in enumerate(waypoints):
        if not isinstance(wp, dict):
            raise ValueError(f"{name}[{i}]: expected an object with gripper, t, q")
        missing = {"gripper", "t", "q"} - wp.keys()
        if missing:
            raise ValueError(f"{name}[{i}]: missing {', '.join(sorted(missing))}")
        if wp["gripper"] not in GRIPPER_NAMES:
            raise ValueError(
                f"{name}[{i}]: unknown gripper {wp['gripper']!r} (expected one of "
                f"{', '.join(GRIPPER_NAMES)})"
            )
        t, q = list(wp["t"]), list(wp["q"])
        if len(t) != 3 or len(q) != 4:
            raise ValueError(f"{name}[{i}]: t needs 3 numbers and q needs 4")
        rows.append([GRIPPER_NAMES.index(wp["gripper"]), *t, *q])
    return validate(np.array(rows, dtype=np.float64).reshape(-1, 8), name=name)


def to_named(traj: np.ndarray) -> list[dict[str, Any]]:
    """Inverse of :func:`from_named`: plain Python floats, quaternions normalised."""
    arr = validate(traj)
    return [
        {"gripper": GRIPPER_NAMES[int(r[0])], "t": r[1:4].tolist(), "q": r[4:8].tolist()}
        for r in arr
    ]


def _steps_between(a: np.ndarray, b: np.ndarray, *, step_t: float, step_r_deg: float) -> int:
    """Number of interpolation steps from waypoint ``a`` to ``b`` (>= 1).

    ``max(ceil(d_T / step_t), ceil(angle_deg / step_r_deg))`` where ``d_T`` is the Euclidean
    distance (m) and the angle is that of the relative rotation; ``k`` steps put ``k - 1``
    new waypoints strictly between ``a`` and ``b``.
    """
    d = float(np.linalg.norm(b[1:4] - a[1:4]))
    ang = math.degrees(float(quaternion.angle(a[4:8], b[4:8])))
    k = max(math.ceil(d / step_t - STEP_EPS), math.ceil(ang / step_r_deg - STEP_EPS))
    return max(k, 1)


def _interpolate(a: np.ndarray, b: np.ndarray, s: float) -> np.ndarray:
    out = np.empty(8)
    out[0] = a[0] if s < 1.0 else b[0]
    out[1:4] = (1.0 - s) * a[1:4] + s * b[1:4]
    out[4:8] = quaternion.slerp(a[4:8], b[4:8], s)
    return out


def interpolate(a: Any, b: Any, s: float) -> np.ndarray:
    """Waypoint at fraction ``s`` in [0, 1] from ``a`` to ``b`` (each ``(8,)``): lerp + slerp.

    The gripper state is ``a``'s for ``s < 1`` and ``b``'s at ``s = 1``. Quaternions are
    normalised first; the result stays on ``a``'s hemisphere (:func:`ml.quaternion.slerp`,
    shortest arc). ValueError on malformed waypoints or ``s`` outside [0, 1].
    """
    try:
        frac = float(s)
    except (TypeError, ValueError):
        frac = math.nan
    if not 0.0 <= frac <= 1.0:
        raise ValueError(f"interpolate: s must be a number in [0, 1], got {s!r}")
    rows = [np.asarray(w, dtype=np.float64) for w in (a, b)]
    if any(r.shape != (8,) for r in rows):
        raise ValueError(
            f"interpolate: waypoints must have shape (8,), got {[r.shape for r in rows]}"
        )
    pair = validate(np.stack(rows), name="interpolate waypoints")
    return _interpolate(pair[0], pair[1], frac)


def smooth(traj: Any, *, step_t: float = 0.01, step_r_deg: float = 5.0) -> np.ndarray:
    """The paper's smooth trajectory: waypoints inserted every <= 1 cm and <= 5 degrees.

    Every original waypoint is kept as given (normalised). Between consecutive waypoints with
    the same gripper state, ``k - 1`` waypoints are inserted at fractions ``j / k``
    (``max(ceil(d_T / step_t), ceil(angle / step_r_deg), 1)``, see ``_steps_between``);
    across a gripper change nothing is inserted. Returns
    ``(m', 8)`` with ``m' >= m``.
    """
    if not (step_t > 0 and step_r_deg > 0):
        raise ValueError("smooth: step_t and step_r_deg must be positive")
    arr = validate(traj)
    out = [arr[0]]
    for a, b in zip(arr[:-1], arr[1:], strict=True):
        if a[0] == b[0]:
            k = _steps_between(a, b, step_t=step_t, step_r_deg=step_r_deg)
            out.extend(_interpolate(a, b, j / k) for j in range(1, k))
        out.append(b)
    return np.array(out)


def _segment_lengths(run: np.ndarray) -> np.ndarray:
    """Lengths of a run's segments in smoothing-step units: max(d / 1 cm, angle / 5 deg)."""
    d = np.linalg.norm(np.diff(run[:, 1:4], axis=0), axis=1) / 0.01
    ang = np.degrees(quaternion.angle(run[:-1, 4:8], run[1:, 4:8])) / 5.0
    out: np.ndarray = np.maximum(d, ang)
    return out


def _allocate(total: int, weights: np.ndarray) -> np.ndarray:
    """Split ``total`` into ``len(weights)`` parts >= 1, the extra by largest remainder."""
    n = len(weights)
    extra = total - n
    counts = np.ones(n, dtype=np.int64)
    if extra == 0:
        return counts
    share = weights / weights.sum() * extra
    base = np.floor(share).astype(np.int64)
    left = extra - int(base.sum())
    order = np.argsort(-(share - base), kind="stable")  # ties: earlier run first
    base[order[:left]] += 1
    out: np.ndarray = counts + base
    return out


def _sample_run(run: np.ndarray, count: int) -> np.ndarray:
    """``count`` waypoints evenly spaced by path length along one constant-gripper run."""
    if count == 1 or len(run) == 1:
        return np.repeat(run[:1], count, axis=0)
    seg = _segment_lengths(run)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    if cum[-1] == 0.0:  # all waypoints identical in pose: spread by index instead
        cum = np.arange(len(run), dtype=np.float64)
    out = np.empty((count, 8))
    for k, pos in enumerate(np.linspace(0.0, cum[-1], count)):
        i = min(int(np.searchsorted(cum, pos, side="right")) - 1, len(run) - 2)
        span = cum[i + 1] - cum[i]
        s = 0.0 if span == 0.0 else min(max((pos - cum[i]) / span, 0.0), 1.0)
        out[k] = _interpolate(run[i], run[i + 1], s)
    out[0], out[-1] = run[0], run[-1]
    return out


def resample(traj: Any, m: int = 15) -> np.ndarray:
    """Resample to exactly ``m`` waypoints keeping the sequence of gripper states.

    The trajectory is cut into runs of constant gripper state. Each run gets at least one
    waypoint, the rest are shared in proportion to the runs' path lengths (largest
    remainder; a run's length counts 1 cm and 5 degrees alike as one step, the smoothing
    units). A run with one waypoint keeps its first pose; longer runs keep both end poses
    and are sampled evenly by path length with lerp + slerp. So every gripper change and the
    poses on both sides of it survive. ValueError if there are more runs than ``m``.
    Paper: "Data Pre-processing" (normalise to the same length, preserve gripper states).
    """
    if m < 1:
        raise ValueError(f"resample: m must be >= 1, got {m}")
    arr = validate(traj)
    cuts = np.flatnonzero(np.diff(arr[:, 0]) != 0) + 1
    runs = np.split(arr, cuts)
    if len(runs) > m:
        raise ValueError(
            f"resample: {len(runs)} gripper-state runs cannot be kept in {m} waypoints"
        )
    lengths = np.array([_segment_lengths(r).sum() if len(r) > 1 else 0.0 for r in runs])
    weights = lengths if lengths.sum() > 0 else np.array([float(len(r)) for r in runs])
    counts = _allocate(m, weights)
    return np.concatenate([_sample_run(r, int(c)) for r, c in zip(runs, counts, strict=True)])


def _frame(origin: Any, q: Any) -> tuple[np.ndarray, np.ndarray]:
    o = np.asarray(origin, dtype=np.float64)
    if o.shape != (3,) or not np.all(np.isfinite(o)):
        raise ValueError(f"frame origin: expected 3 finite numbers, got {o!r}")
    return o, quaternion.normalized(np.asarray(q, dtype=np.float64).reshape(4), name="frame q")


def to_world(traj: Any, origin: Any, q: Any) -> np.ndarray:
    """Part-frame trajectory to world: ``t_w = R t + origin``, ``q_w = q * q_part``.

    ``origin (3,)`` and ``q (4,)`` x-y-z-w give the part frame in the world (PartRec.origin/q).
    """
    arr = validate(traj)
    o, qf = _frame(origin, q)
    out = arr.copy()
    out[:, 1:4] = arr[:, 1:4] @ quaternion.to_matrix(qf).T + o
    out[:, 4:8] = quaternion.multiply(np.broadcast_to(qf, (len(arr), 4)), arr[:, 4:8])
    return out


def to_part(traj: Any, origin: Any, q: Any) -> np.ndarray:
    """World-frame trajectory to the part frame; the inverse of :func:`to_world`."""
    arr = validate(traj)
    o, qf = _frame(origin, q)
    out = arr.copy()
    out[:, 1:4] = (arr[:, 1:4] - o) @ quaternion.to_matrix(qf)
    inv = quaternion.inverse(qf)
    out[:, 4:8] = quaternion.multiply(np.broadcast_to(inv, (len(arr), 4)), arr[:, 4:8])
    return out
