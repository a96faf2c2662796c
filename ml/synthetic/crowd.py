"""Crowd demonstrators: realistic good demonstrations and the ways crowds go wrong (paper
"Label Noise" and Fig. "Examples from our dataset": trajectories "vary in quality from being
likely to complete the manipulation task successfully to being unlikely to do so").

Good demonstrations are the expert's motion done by a different hand: grasp point off by a few
millimetres, the hand tilted a few degrees, a different pre-grasp distance, the joint moved
75-115 % of the way, 1 to 5 waypoints along the motion instead of 3, sometimes a repeated
waypoint, sometimes closing on arrival or skipping the retreat, and per-waypoint jitter -- so
that their waypoint counts and timing differ from the expert's and from each other.

Noise kinds (recorded as ``meta["noise"]``):

* ``wrong_direction``: the joint moved the other way (a cup held above the spout);
* ``wrong_axis``: rotated about / slid along a perpendicular axis (the cup beside the spout);
* ``offset_grasp``: the motion done 7-15 cm away from the part;
* ``gripper_never_closed``: the gripper never closes (or never holds the cup);
* ``seed_unedited``: the seed trajectory (another object's demonstration) submitted as it was;
* ``random_waypoints``: a handful of unrelated waypoints.
"""

from __future__ import annotations

import numpy as np

from ml.synthetic.geometry import perpendicular, unit
from ml.synthetic.motions import HOLD, Style, Task

NOISE_KINDS = (
    "wrong_direction",
    "wrong_axis",
    "offset_grasp",
    "gripper_never_closed",
    "seed_unedited",
    "random_waypoints",
)
NOISE_WEIGHTS = np.array([0.2, 0.15, 0.2, 0.15, 0.2, 0.1])


def good_style(rng: np.random.Generator) -> Style:
    """A careful crowd worker's way of doing the task."""
    steps = int(rng.integers(1, 6))
    n_way = 4 + steps
    return Style(
        pre=float(rng.uniform(0.05, 0.15)),
        retreat=0.0 if rng.random() < 0.2 else float(rng.uniform(0.04, 0.15)),
        steps=steps,
        amount_scale=float(rng.uniform(0.75, 1.15)),
        offset=tuple(rng.normal(0.0, 0.004, 3).tolist()),
        tilt=tuple(rng.normal(0.0, np.radians(4.0), 3).tolist()),
        close_on_arrival=bool(rng.random() < 0.3),
        dwell=int(rng.integers(0, n_way)) if rng.random() < 0.2 else -1,
        jitter_t=0.003,
        jitter_r=np.radians(2.0),
    )


def noisy_style(kind: str, task: Task, rng: np.random.Generator) -> Style:
    """The style of a demonstration spoiled in way ``kind`` (one of the build-based kinds)."""
    base = good_style(rng)
    fields = base.__dict__.copy()
    if kind == "wrong_direction":
        if task.program == HOLD:
            fields["offset"] = tuple((task.up * rng.uniform(0.12, 0.2)).tolist())
        else:
            fields["amount_scale"] = -float(rng.uniform(0.7, 1.2))
    elif kind == "wrong_axis":
        if task.program == HOLD:
            fields["offset"] = tuple(
                (task.side * rng.choice([-1, 1]) * rng.uniform(0.1, 0.18)).tolist()
            )
        else:
            fields["wrong_axis"] = True
    elif kind == "offset_grasp":
        raw = perpendicular(task.approach) * rng.normal() + task.side * rng.normal()
        direction = unit(raw) if np.linalg.norm(raw) > 1e-6 else task.side
        fields["offset"] = tuple((direction * rng.uniform(0.07, 0.15)).tolist())
    elif kind == "gripper_never_closed":
        fields["never_close"] = True
    else:
        raise ValueError(f"noise kind {kind!r} is not built from a style")
    return Style(**fields)
