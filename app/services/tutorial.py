"""The tutorial task's check: did the worker move a waypoint and toggle the gripper?

The paper's workers did "a 2-minute tutorial task" after the instructional video (Section
"Robobarista Dataset"); ours passes when the submitted trajectory shows both edits the editor is
about, compared with the seed the server issued:

* **moved**: some waypoint lies at least :data:`MOVE_MIN_M` (1 cm) from the seed's path (the
  polyline through the seed's waypoints, part frame). Measuring to the path rather than to the
  seed's waypoints means that a waypoint inserted on a grey, interpolated mark (which lies on
  the path) does not count as a move, while any real drag does.
* **toggled**: the gripper sequence differs from the seed's: the run-length-compressed state
  sequences differ (open-closed-open vs open-closed-open-closed...), or, with as many waypoints
  as the seed, the per-waypoint states differ (a toggle that only shifts where a run ends).
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import groupby

import numpy as np

MOVE_MIN_M = 0.01


@dataclass(frozen=True)
class TutorialCheck:
    moved_m: float  # largest distance of a waypoint from the seed's path (m)
    moved: bool
    toggled: bool

    @property
    def passed(self) -> bool:
        return self.moved and self.toggled

    def failure(self) -> str:
        """What the worker still has to do (empty when passed)."""
        todo = []
        if not self.moved:
            todo.append(
                f"drag a waypoint at least 1 cm with the arrows (moved so far: "
                f"{self.moved_m * 100:.1f} cm)"
            )
        if not self.toggled:
            todo.append("click the gripper to open or close it at a waypoint")
        return "; ".join(todo)


def distance_to_path(points: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Distance (m) of each of ``points (n, 3)`` to the polyline ``path (k, 3)``: ``(n,)``."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    v = np.asarray(path, dtype=np.float64).reshape(-1, 3)
    if len(v) == 1:
        return np.asarray(np.linalg.norm(p - v[0], axis=1))
    a, b = v[:-1], v[1:]  # (k-1, 3) segments
    ab = b - a
    denom = np.einsum("ij,ij->i", ab, ab)
    denom[denom == 0] = 1.0
    s = np.einsum("nij,ij->ni", p[:, None, :] - a[None], ab) / denom  # (n, k-1)
    s = np.clip(s, 0.0, 1.0)
    closest = a[None] + s[..., None] * ab[None]
    return np.asarray(np.linalg.norm(p[:, None, :] - closest, axis=2).min(axis=1))


def check(seed: np.ndarray, edited: np.ndarray) -> TutorialCheck:
    """Compare ``edited`` with ``seed`` (both ``(m, 8)`` contract arrays, part frame)."""
    moved_m = float(distance_to_path(edited[:, 1:4], seed[:, 1:4]).max()) if len(edited) else 0.0
    g_seed = [int(g) for g in seed[:, 0]]
    g_edit = [int(g) for g in edited[:, 0]]
    runs_seed = [g for g, _ in groupby(g_seed)]
    runs_edit = [g for g, _ in groupby(g_edit)]
    toggled = runs_seed != runs_edit or (len(g_seed) == len(g_edit) and g_seed != g_edit)
    return TutorialCheck(moved_m=moved_m, moved=moved_m >= MOVE_MIN_M - 1e-12, toggled=toggled)
