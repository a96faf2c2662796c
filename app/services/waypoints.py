"""Server-side checks of waypoints sent by the editor (drafts, submissions, tutorial).

The wire form is the crowd API's ``[{"gripper": "open"|"closed"|"holding", "t": [x, y, z],
"q": [x, y, z, w]}, ...]`` in the part frame (DESIGN.md, "Trajectory array"). The rules, each
failing with a message that names the waypoint and the field:

* schema: a list of objects with exactly ``gripper``, ``t`` (3 numbers), ``q`` (4 numbers);
* every number finite (JSON may smuggle ``NaN``/``Infinity`` through Python's parser);
* quaternions: a zero-length one (norm < 1e-6) is refused; one within 1 % of unit length is
  normalised (browsers send float32-rounded rotations); anything else is refused;
* count: a submission needs 2 to 200 waypoints (a demonstration has at least an approach and
  one more pose; 200 is ten times the longest trajectory in the paper's data and bounds the
  payload); a draft may hold 0 to 200 (work in progress);
* workspace: every position inside the box ``[-0.6, 0.6] m`` on each axis of the part frame,
  centred on the part-frame origin. A PR2 arm reaches about 0.9 m, and no sensible approach to a
  part starts more than 60 cm from it; a point outside is a drag that went astray.

Returns the normalised named form (plain floats) and the ``(m, 8)`` contract array.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ml.trajectory import GRIPPER_NAMES

WORKSPACE_HALF_EXTENT_M = 0.6
MIN_SUBMIT_WAYPOINTS = 2
MAX_WAYPOINTS = 200
QUAT_ZERO_NORM = 1e-6
QUAT_UNIT_TOLERANCE = 0.01


class WaypointError(ValueError):
    """A waypoint list that breaks one rule; the message is meant for the worker."""


def _numbers(value: Any, n: int, where: str) -> list[float]:
    if not isinstance(value, list | tuple) or len(value) != n:
        raise WaypointError(f"{where}: expected a list of {n} numbers")
    out = []
    for k, x in enumerate(value):
        if isinstance(x, bool) or not isinstance(x, int | float):
            raise WaypointError(f"{where}[{k}]: {x!r} is not a number")
        xf = float(x)
        if not math.isfinite(xf):
            raise WaypointError(f"{where}[{k}]: {x!r} is not a finite number")
        out.append(xf)
    return out


def check_waypoints(
    raw: Any, *, min_count: int = MIN_SUBMIT_WAYPOINTS, name: str = "waypoints"
) -> tuple[list[dict[str, Any]], np.ndarray]:
    """Validate ``raw`` (decoded JSON) by the rules above; ``WaypointError`` on the first break.

    Returns ``(named, array)``: the normalised wire form and the ``(m, 8)`` float64 array.
    """
    if not isinstance(raw, list):
        raise WaypointError(f"{name}: expected a list of waypoints")
    if len(raw) < min_count:
        raise WaypointError(
            f"{name}: a demonstration needs at least {min_count} waypoints, got {len(raw)}"
        )
    if len(raw) > MAX_WAYPOINTS:
        raise WaypointError(f"{name}: at most {MAX_WAYPOINTS} waypoints, got {len(raw)}")
    named: list[dict[str, Any]] = []
    rows = np.zeros((len(raw), 8))
    h = WORKSPACE_HALF_EXTENT_M
    for i, wp in enumerate(raw):
        where = f"{name}[{i}]"
        if not isinstance(wp, dict):
            raise WaypointError(f"{where}: expected an object with gripper, t and q")
        missing = {"gripper", "t", "q"} - wp.keys()
        if missing:
            raise WaypointError(f"{where}: missing {', '.join(sorted(missing))}")
        unknown = wp.keys() - {"gripper", "t", "q"}
        if unknown:
            raise WaypointError(f"{where}: unknown field {', '.join(sorted(map(str, unknown)))}")
        gripper = wp["gripper"]
        if gripper not in GRIPPER_NAMES:
            raise WaypointError(
                f"{where}.gripper: {gripper!r} is not one of {', '.join(GRIPPER_NAMES)}"
            )
        t = _numbers(wp["t"], 3, f"{where}.t")
        q = _numbers(wp["q"], 4, f"{where}.q")
        norm = math.sqrt(sum(x * x for x in q))
        if norm < QUAT_ZERO_NORM:
            raise WaypointError(f"{where}.q: the rotation quaternion has zero length")
        if abs(norm - 1.0) > QUAT_UNIT_TOLERANCE:
            raise WaypointError(
                f"{where}.q: the rotation quaternion has length {norm:.4g}; send a unit "
                "quaternion (x, y, z, w)"
            )
        q = [x / norm for x in q]
        outside = [f"{'xyz'[k]}={t[k]:+.3f} m" for k in range(3) if abs(t[k]) > h]
        if outside:
            raise WaypointError(
                f"{where}.t: {', '.join(outside)} is outside the workspace (within {h} m of "
                "the part on each axis); move the waypoint closer to the object"
            )
        named.append({"gripper": gripper, "t": t, "q": q})
        rows[i] = [GRIPPER_NAMES.index(gripper), *t, *q]
    return named, rows


def named_from_rows(rows: Any) -> list[dict[str, Any]]:
    """``(m, 8)`` contract rows (e.g. ``Demonstration.waypoints``) to the wire form."""
    out = []
    for r in np.asarray(rows, dtype=np.float64).reshape(-1, 8):
        out.append(
            {"gripper": GRIPPER_NAMES[int(r[0])], "t": r[1:4].tolist(), "q": r[4:8].tolist()}
        )
    return out


def rows_from_named(named: list[dict[str, Any]]) -> np.ndarray:
    """The server's own wire waypoints (a seed) as ``(m, 8)`` rows, without the worker checks."""
    out = np.zeros((len(named), 8))
    for i, wp in enumerate(named):
        out[i] = [GRIPPER_NAMES.index(wp["gripper"]), *wp["t"], *wp["q"]]
    return out
