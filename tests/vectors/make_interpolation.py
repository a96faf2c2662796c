"""Rebuild tests/vectors/interpolation.json from ml.trajectory (the editor's shared vectors).

    .venv/bin/python tests/vectors/make_interpolation.py          # rewrite the file
    .venv/bin/python tests/vectors/make_interpolation.py --check  # exit 1 if it is stale

Rows are the contract layout [g, tx, ty, tz, qx, qy, qz, qw]. The browser (webclient) checks
its lerp/slerp and 1 cm / 5 degree smoothing against these within ``tolerance``. Rules the
vectors pin down: slerp negates the second quaternion only when the dot product (summed left
to right) is < 0, and returns a unit quaternion on the first one's hemisphere; the gripper of
an interpolated waypoint is a's for s < 1 and b's at s = 1; step counts are
max(ceil(d / step_t - 1e-9), ceil(angle_deg / step_r_deg - 1e-9), 1); nothing is inserted
between waypoints whose gripper states differ.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

from ml import trajectory

PATH = Path(__file__).with_name("interpolation.json")
STEP_T, STEP_R_DEG, TOLERANCE = 0.01, 5.0, 1e-9


def quat(axis: tuple[float, float, float], deg: float) -> list[float]:
    ax = np.asarray(axis, float) / np.linalg.norm(axis)
    h = math.radians(deg) / 2
    return [*(math.sin(h) * ax).tolist(), math.cos(h)]


def wp(g: int, t: tuple[float, float, float], q: list[float]) -> list[float]:
    return [float(g), *map(float, t), *map(float, q)]


IDENT = [0.0, 0.0, 0.0, 1.0]
Z30, Z100 = quat((0, 0, 1), 30), quat((0, 0, 1), 100)
NEG_Z100 = [-x for x in Z100]
TILT = quat((1, 2, 3), 40)
NEAR = quat((1, 2, 3), 40 + 1e-7)
TURN = [0.0, 0.0, 1.0, 0.0]  # 180 degrees about z; dot with IDENT is exactly 0

INTERPOLATE = [
    (
        "halfway translation and rotation",
        wp(0, (0, 0, 0), IDENT),
        wp(0, (0.1, -0.2, 0.3), Z100),
        0.5,
    ),
    ("shortest arc: q vs -q", wp(0, (0, 0, 0), Z30), wp(0, (0, 0, 0), NEG_Z100), 0.3),
    ("near-identical quaternions", wp(1, (0.01, 0, 0), TILT), wp(1, (0.02, 0, 0), NEAR), 0.25),
    ("180-degree turn", wp(2, (0, 0, 0), IDENT), wp(2, (0, 0, 0), TURN), 0.5),
    (
        "gripper change, s < 1 keeps a's state",
        wp(0, (0, 0, 0), IDENT),
        wp(1, (0, 0, 0.1), Z30),
        0.7,
    ),
    (
        "gripper change, s = 1 takes b's state",
        wp(0, (0, 0, 0), IDENT),
        wp(1, (0, 0, 0.1), Z30),
        1.0,
    ),
    ("s = 0", wp(1, (0.3, 0.2, 0.1), TILT), wp(1, (0, 0, 0), NEG_Z100), 0.0),
    (
        "unnormalised input",
        wp(0, (0, 0, 0), [0, 0, 0, 2.0]),
        wp(0, (0, 0, 0), [0, 0, 3.0, 3.0]),
        0.5,
    ),
]

SMOOTH = [
    ("long translation (25 cm)", [wp(0, (0, 0, 0), IDENT), wp(0, (0.25, 0, 0), IDENT)]),
    ("exact multiple of the step (3 cm)", [wp(0, (0, 0, 0), IDENT), wp(0, (0, 0.03, 0), IDENT)]),
    ("pure rotation (100 degrees)", [wp(1, (0, 0, 0.1), IDENT), wp(1, (0, 0, 0.1), Z100)]),
    ("q vs -q takes the short way", [wp(0, (0, 0, 0), Z30), wp(0, (0.02, 0, 0), NEG_Z100)]),
    ("180-degree turn", [wp(2, (0, 0, 0), IDENT), wp(2, (0, 0, 0), TURN)]),
    ("near-identical quaternions", [wp(0, (0, 0, 0), TILT), wp(0, (0.001, 0, 0), NEAR)]),
    (
        "gripper changes are not interpolated",
        [
            wp(0, (0, 0, 0.2), IDENT),
            wp(0, (0, 0, 0.05), IDENT),
            wp(1, (0, 0, 0), Z30),
            wp(1, (0.04, 0, 0), Z100),
            wp(2, (0.04, 0.05, 0), TILT),
        ],
    ),
    ("single waypoint", [wp(1, (0.1, 0.2, 0.3), TILT)]),
    ("two equal waypoints", [wp(0, (0.1, 0, 0), Z30), wp(0, (0.1, 0, 0), Z30)]),
    (
        "translation and rotation together",
        [wp(0, (0, 0, 0), IDENT), wp(0, (0.02, 0.01, 0), TILT), wp(0, (0.05, -0.1, 0.02), Z100)],
    ),
]


def build() -> dict:
    interp = []
    for name, a, b, s in INTERPOLATE:
        av, bv = trajectory.validate([a])[0], trajectory.validate([b])[0]
        out = trajectory.interpolate(av, bv, s)
        interp.append({"name": name, "a": a, "b": b, "s": s, "expected": out.tolist()})
    smooth = []
    for name, rows in SMOOTH:
        out = trajectory.smooth(np.array(rows), step_t=STEP_T, step_r_deg=STEP_R_DEG)
        smooth.append({"name": name, "waypoints": rows, "expected": out.tolist()})
    return {
        "version": 1,
        "step_t": STEP_T,
        "step_r_deg": STEP_R_DEG,
        "tolerance": TOLERANCE,
        "interpolate": interp,
        "smooth": smooth,
    }


def render() -> str:
    return json.dumps(build(), indent=1) + "\n"


if __name__ == "__main__":
    if "--check" in sys.argv:
        sys.exit(0 if PATH.read_text() == render() else 1)
    PATH.write_text(render())
