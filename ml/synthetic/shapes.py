"""Part families: the shape of each manipulable part, how it moves, and what can be done to it.

Every builder works in the part's **mount frame** on a body face: ``e1`` (x) is the face's
"right", ``e2`` (y) the face's "up" (world up on a front or side face; towards the back on the
top face) and ``e3`` (z) the outward normal; the origin is the mount point on the surface.
A builder returns a :class:`PartShape`: a small trimesh, the :class:`~ml.synthetic.geometry.Joint`
(articulation), where and how a gripper takes hold (:class:`Grasp`) and the actions that make
sense for it (:class:`Action`: the signed joint amount of the correct motion and the gripper
program). The generator moves all of it into the world and expresses the trajectories in the
part frame that ``ml.frames.part_frame`` computes from the scanned cloud.

Families (issue 2 item 7): knob and dial (rotate about their axis, which is horizontal on a
front face and vertical on a top face), lever (arm pulled down or pushed up about a hub, a
flush handle turning about the face normal, a toaster slider), handle (door or lid on a
revolute hinge), button (pressed along its axis), switch (toggle flipped about a horizontal
axis), nozzle/spout (fixed; hold a cup under its tip), push bar (pressed in, sliding or hinged
at the top) and drawer pull (prismatic, pulled out). Shared motion patterns across objects
come from sharing these builders: an espresso machine's steam lever and a urinal's flush handle
are both levers pushed down.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import trimesh

from ml.synthetic.geometry import Joint

E1 = np.array([1.0, 0.0, 0.0])
E2 = np.array([0.0, 1.0, 0.0])
E3 = np.array([0.0, 0.0, 1.0])
_SECTIONS = 16
# Gripper programs (see ml/synthetic/motions.py): grasp = open, close on the part, move with
# the joint, release, retreat; push = close into a fist, press along the joint, retreat;
# hold = carry a held cup under a spout and back.
GRASP, PUSH, HOLD = "grasp", "push", "hold"


@dataclass(frozen=True)
class Grasp:
    """Where the fingertips act (``point``), the unit ``approach`` direction (the gripper moves
    along it to reach the point) and the unit direction the ``fingers`` close along."""

    point: np.ndarray
    approach: np.ndarray
    fingers: np.ndarray


@dataclass(frozen=True)
class Action:
    """One correct way to operate a part: ``key`` (e.g. ``cw``, ``down``, ``open``), the signed
    joint ``amount`` (rad or m; 0 for hold), the gripper ``program`` and, for ``hold``, the
    ``target`` point where the held cup goes (mount frame)."""

    key: str
    amount: float
    program: str
    target: np.ndarray | None = None


@dataclass
class PartShape:
    family: str  # expert label: knob, dial, lever, handle, button, switch, nozzle, ...
    variant: str  # geometry variant, e.g. "front", "top", "arm_out", "door_v"
    mesh: trimesh.Trimesh  # mount frame
    joint: Joint  # mount frame
    grasp: Grasp  # mount frame
    actions: list[Action]
    color: np.ndarray  # (3,) float 0..1, base colour of the material
    glossy: bool = False  # chrome / glass: more dropouts in the scan
    # Rotationally symmetric about the approach (a round button, a held cup): the hand's roll
    # is arbitrary, so the expert takes it from the part frame's x axis (ml/synthetic/motions).
    roll_free: bool = False
    meta: dict[str, float] = field(default_factory=dict)


def _cyl(radius: float, a: np.ndarray, b: np.ndarray) -> trimesh.Trimesh:
    mesh: trimesh.Trimesh = trimesh.creation.cylinder(
        radius=radius, segment=np.stack([a, b]), sections=_SECTIONS
    )
    return mesh


def _box(extents: tuple[float, float, float], centre: np.ndarray) -> trimesh.Trimesh:
    tf = np.eye(4)
    tf[:3, 3] = centre
    mesh: trimesh.Trimesh = trimesh.creation.box(extents=extents, transform=tf)
    return mesh


def _ball(radius: float, centre: np.ndarray) -> trimesh.Trimesh:
    mesh: trimesh.Trimesh = trimesh.creation.icosphere(subdivisions=1, radius=radius)
    mesh.apply_translation(centre)
    return mesh


def _join(*meshes: trimesh.Trimesh) -> trimesh.Trimesh:
    mesh = trimesh.util.concatenate(list(meshes))
    assert isinstance(mesh, trimesh.Trimesh)
    return mesh


def _u(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(rng.uniform(lo, hi))


_DARK = np.array([0.12, 0.12, 0.13])
_CHROME = np.array([0.72, 0.73, 0.75])
_RED = np.array([0.75, 0.12, 0.1])
_WHITE = np.array([0.88, 0.88, 0.86])


def _material(rng: np.random.Generator, options: list[np.ndarray]) -> np.ndarray:
    base = options[int(rng.integers(len(options)))]
    return np.clip(base + rng.normal(0, 0.03, 3), 0, 1)


# ---------------------------------------------------------------------------------------------
# Builders. `mount` is "front" (also side faces) or "top".


def knob(rng: np.random.Generator, mount: str) -> PartShape:
    """Oval knob with a grip fin along its long axis (e1); rotates about its own axis (e3):
    horizontal on a front face, vertical on a top face. ``cw`` is clockwise as seen from
    outside (looking along -e3), i.e. a negative angle about e3. The fingers pinch across the
    narrow width (along e2)."""
    r = _u(rng, 0.012, 0.024)
    h = _u(rng, 0.35, 0.6) * 2 * r
    fin = _box((2 * r * 0.95, 0.005, 0.008), np.array([0, 0, h + 0.004]))
    mesh = _join(_cyl(r, np.zeros(3), E3 * h), fin)
    stretch = np.diag([_u(rng, 1.25, 1.45), 1.0, 1.0, 1.0])  # oval: longer along e1
    mesh.apply_transform(stretch)
    angle = _u(rng, np.radians(60), np.radians(120))
    return PartShape(
        "knob",
        mount,
        mesh,
        Joint("revolute", E3, np.zeros(3), (-np.pi, np.pi)),
        Grasp(E3 * (h * 0.8), -E3, E2),
        [Action("cw", -angle, GRASP), Action("ccw", angle, GRASP)],
        _material(rng, [_DARK, _CHROME, _WHITE]),
        meta={"radius": r},
    )


def dial(rng: np.random.Generator, mount: str) -> PartShape:
    """Large flat dial with a pointer ridge on a front face; turned further than a knob."""
    r = _u(rng, 0.028, 0.045)
    h = _u(rng, 0.01, 0.016)
    ridge = _box((0.006, 1.6 * r, 0.01), np.array([0, 0, h + 0.005]))
    mesh = _join(_cyl(r, np.zeros(3), E3 * h), ridge)
    angle = _u(rng, np.radians(90), np.radians(200))
    return PartShape(
        "dial",
        mount,
        mesh,
        Joint("revolute", E3, np.zeros(3), (-1.2 * np.pi, 1.2 * np.pi)),
        Grasp(E3 * (h + 0.006), -E3, E1),
        [Action("cw", -angle, GRASP), Action("ccw", angle, GRASP)],
        _material(rng, [_DARK, _WHITE, _CHROME]),
        meta={"radius": r},
    )


def lever_out(rng: np.random.Generator, mount: str) -> PartShape:
    """Lever arm sticking out of the face and up from a hub that turns about e1 (espresso
    steam lever, faucet lever). Positive angles about e1 swing the arm's tip down."""
    alpha = _u(rng, np.radians(5), np.radians(30))
    length = _u(rng, 0.09, 0.15)
    hub = E3 * 0.02
    d = np.cos(alpha) * E3 + np.sin(alpha) * E2
    tip = hub + d * length
    mesh = _join(
        _cyl(0.012, hub - E1 * 0.012, hub + E1 * 0.012),
        _cyl(0.007, hub, tip),
        _ball(0.013, tip),
        _cyl(0.008, np.zeros(3), hub),
    )
    down = _u(rng, np.radians(35), np.radians(55))
    return PartShape(
        "lever",
        "arm_out",
        mesh,
        Joint("revolute", E1, hub, (-1.0, 1.0)),
        Grasp(hub + d * length * 0.85, -E2, E1),
        [Action("down", down, GRASP), Action("up", -down * 0.8, GRASP)],
        _material(rng, [_CHROME, _DARK]),
        glossy=True,
        meta={"length": length},
    )


def lever_side(rng: np.random.Generator, mount: str) -> PartShape:
    """Flush handle: an arm along ±e1 from a hub that turns about the face normal e3 (urinal,
    toilet tank). Which way is "down" depends on the side the arm points to. The hand comes
    from above and pinches across the arm, as on an espresso lever, so that in the part frame
    (x along the arm) pushing either down is the same motion (paper, Fig. 1: espresso handle
    and urinal flush handle)."""
    side = 1.0 if rng.random() < 0.5 else -1.0
    length = _u(rng, 0.08, 0.14)
    hub = E3 * 0.025
    tip = hub + side * E1 * length
    mesh = _join(
        _cyl(0.016, np.zeros(3), hub + E3 * 0.005), _cyl(0.007, hub, tip), _ball(0.011, tip)
    )
    down = _u(rng, np.radians(30), np.radians(50))
    # About e3, +angle swings +e1 towards +e2 (up): down is -side.
    return PartShape(
        "lever",
        "arm_side",
        mesh,
        Joint("revolute", E3, hub, (-0.9, 0.9)),
        Grasp(hub + side * E1 * length * 0.85, -E2, -E3),
        [Action("down", -side * down, GRASP), Action("up", side * down * 0.8, GRASP)],
        _material(rng, [_CHROME]),
        glossy=True,
        meta={"length": length, "side": side},
    )


def lever_slider(rng: np.random.Generator, mount: str) -> PartShape:
    """Toaster-style lever: a tab in a vertical slot, pushed straight down (prismatic -e2)."""
    w, depth = _u(rng, 0.03, 0.05), _u(rng, 0.03, 0.045)
    mesh = _join(
        _box((w, 0.012, depth), E3 * (depth / 2)), _box((0.01, 0.1, 0.004), np.zeros(3) - E2 * 0.05)
    )
    travel = _u(rng, 0.06, 0.09)
    return PartShape(
        "lever",
        "slider",
        mesh,
        Joint("prismatic", E2, np.zeros(3), (-0.1, 0.0)),
        Grasp(E3 * (depth * 0.7) + E2 * 0.006, -E2, E1),
        [Action("down", -travel, PUSH)],
        _material(rng, [_DARK, _CHROME]),
        meta={"travel": travel},
    )


def _bar(length: float, along: np.ndarray, standoff: float, radius: float) -> trimesh.Trimesh:
    a, b = -along * length / 2, along * length / 2
    return _join(
        _cyl(radius, a + E3 * standoff, b + E3 * standoff),
        _cyl(radius * 0.8, a * 0.92, a * 0.92 + E3 * standoff),
        _cyl(radius * 0.8, b * 0.92, b * 0.92 + E3 * standoff),
    )


def handle_door_vertical(rng: np.random.Generator, mount: str) -> PartShape:
    """Vertical bar handle on a door hinged about a vertical axis at distance ``reach`` to one
    side (fridge, microwave). Opening swings the handle outwards (+e3)."""
    side = 1.0 if rng.random() < 0.5 else -1.0  # handle is at +side*e1 from the hinge
    length, standoff = _u(rng, 0.14, 0.3), _u(rng, 0.03, 0.045)
    reach = _u(rng, 0.2, 0.42)
    hinge = -side * E1 * reach
    swing = _u(rng, np.radians(50), np.radians(90))
    # About e2, +angle turns +e1 towards -e3: the door opens for -side.
    lim = (-1.8, 0.0) if side > 0 else (0.0, 1.8)
    return PartShape(
        "handle",
        "door_v",
        _bar(length, E2, standoff, 0.011),
        Joint("revolute", E2, hinge, lim),
        Grasp(E3 * standoff, -E3, E1),
        [Action("open", -side * swing, GRASP)],
        _material(rng, [_CHROME, _DARK, _WHITE]),
        glossy=True,
        meta={"reach": reach, "side": side},
    )


def handle_door_horizontal(rng: np.random.Generator, mount: str) -> PartShape:
    """Horizontal bar handle on a door hinged along its bottom edge (oven): opening swings the
    handle out and down about e1 (positive angle)."""
    length, standoff = _u(rng, 0.25, 0.45), _u(rng, 0.03, 0.05)
    drop = _u(rng, 0.22, 0.38)
    swing = _u(rng, np.radians(50), np.radians(85))
    return PartShape(
        "handle",
        "door_h",
        _bar(length, E1, standoff, 0.011),
        Joint("revolute", E1, -E2 * drop, (0.0, 1.6)),
        Grasp(E3 * standoff, -E3, E2),
        [Action("open", swing, GRASP)],
        _material(rng, [_CHROME, _DARK]),
        glossy=True,
        meta={"drop": drop},
    )


def handle_lid(rng: np.random.Generator, mount: str) -> PartShape:
    """Lid tab at the front edge of a top face (rice cooker, toilet): the lid is hinged along
    e1 at ``depth`` behind it, so opening lifts the tab (negative angle about e1)."""
    w, out = _u(rng, 0.05, 0.1), _u(rng, 0.025, 0.04)
    depth = _u(rng, 0.2, 0.35)
    mesh = _join(
        _box((w, out, 0.012), -E2 * (out / 2) + E3 * 0.008), _box((w * 0.6, 0.01, 0.01), E3 * 0.005)
    )
    swing = _u(rng, np.radians(60), np.radians(95))
    return PartShape(
        "handle",
        "lid",
        mesh,
        Joint("revolute", E1, E2 * depth, (-1.7, 0.0)),
        Grasp(-E2 * (out * 0.7) + E3 * 0.008, E2, E3),
        [Action("open", -swing, GRASP)],
        _material(rng, [_DARK, _WHITE]),
        meta={"depth": depth},
    )


def button(rng: np.random.Generator, mount: str) -> PartShape:
    """Round or square push button, pressed along -e3 by a few millimetres."""
    h = _u(rng, 0.005, 0.012)
    if rng.random() < 0.6:
        r = _u(rng, 0.007, 0.016)
        mesh = _cyl(r, np.zeros(3), E3 * h)
    else:
        a, b = _u(rng, 0.014, 0.035), _u(rng, 0.012, 0.02)
        mesh = _box((a, b, h), E3 * (h / 2))
    press = _u(rng, 0.006, 0.01)
    return PartShape(
        "button",
        mount,
        mesh,
        Joint("prismatic", E3, np.zeros(3), (-0.012, 0.0)),
        Grasp(E3 * h, -E3, E1),
        [Action("press", -press, PUSH)],
        _material(rng, [_DARK, _RED, _WHITE, _CHROME]),
        roll_free=True,
    )


def switch(rng: np.random.Generator, mount: str) -> PartShape:
    """Toggle switch: a short stick on a plate, flipped about e1 between up and down. The scan
    shows it in one position; the action flips it to the other (``up``: negative angle)."""
    is_up = rng.random() < 0.5
    beta = np.radians(25) * (1 if is_up else -1)
    length = _u(rng, 0.012, 0.02)
    d = np.cos(beta) * E3 + np.sin(beta) * E2
    plate = _box((0.035, 0.03, 0.005), E3 * 0.0025)
    mesh = _join(plate, _cyl(0.004, E3 * 0.005, E3 * 0.005 + d * length))
    flip = _u(rng, np.radians(40), np.radians(55))
    action = Action("down", flip, GRASP) if is_up else Action("up", -flip, GRASP)
    return PartShape(
        "switch",
        mount,
        mesh,
        Joint("revolute", E1, E3 * 0.005, (-1.0, 1.0)),
        Grasp(E3 * 0.005 + d * length * 0.8, -E3, E1),
        [action],
        _material(rng, [_DARK, _CHROME, _RED]),
        meta={"up": float(is_up)},
    )


def nozzle_front(rng: np.random.Generator, mount: str) -> PartShape:
    """Spout sticking out of a front face and bending down (espresso machine, dispenser); the
    cup is held ``gap`` below its tip."""
    reach, drop, r = _u(rng, 0.05, 0.12), _u(rng, 0.02, 0.05), _u(rng, 0.006, 0.012)
    bend = E3 * reach
    tip = bend - E2 * drop
    mesh = _join(_cyl(r, np.zeros(3), bend), _cyl(r, bend + E2 * r, tip), _ball(r, bend))
    gap = _u(rng, 0.07, 0.12)
    return PartShape(
        "nozzle",
        "front",
        mesh,
        Joint("fixed", E3, np.zeros(3), (0.0, 0.0)),
        Grasp(tip - E2 * gap, -E3, E1),
        [Action("hold", 0.0, HOLD, target=tip - E2 * gap)],
        _material(rng, [_CHROME, _DARK]),
        glossy=True,
        roll_free=True,
        meta={"reach": reach},
    )


def nozzle_top(rng: np.random.Generator, mount: str) -> PartShape:
    """Faucet spout rising from a top face and arching forward (-e2) and down (sink)."""
    rise, reach, r = _u(rng, 0.2, 0.3), _u(rng, 0.08, 0.16), _u(rng, 0.01, 0.015)
    top = E3 * rise
    front = top - E2 * reach
    tip = front - E3 * 0.03
    mesh = _join(_cyl(r, np.zeros(3), top), _cyl(r, top, front), _cyl(r, front, tip), _ball(r, top))
    gap = _u(rng, 0.08, 0.14)
    return PartShape(
        "nozzle",
        "top",
        mesh,
        Joint("fixed", E3, np.zeros(3), (0.0, 0.0)),
        Grasp(tip - E3 * gap, E2, E1),
        [Action("hold", 0.0, HOLD, target=tip - E3 * gap)],
        _material(rng, [_CHROME]),
        glossy=True,
        roll_free=True,
        meta={"reach": reach},
    )


def push_bar(rng: np.random.Generator, mount: str) -> PartShape:
    """Wide bar on standoffs that slides in along -e3 (soap dispenser plate, door bar)."""
    w, hgt, thick = _u(rng, 0.12, 0.3), _u(rng, 0.02, 0.04), _u(rng, 0.015, 0.025)
    mesh = _join(
        _box((w, hgt, thick), E3 * (0.02 + thick / 2)), _box((w * 0.8, hgt * 0.5, 0.02), E3 * 0.01)
    )
    travel = _u(rng, 0.015, 0.04)
    return PartShape(
        "push_bar",
        "slide",
        mesh,
        Joint("prismatic", E3, np.zeros(3), (-0.05, 0.0)),
        Grasp(E3 * (0.02 + thick), -E3, E2),
        [Action("push", -travel, PUSH)],
        _material(rng, [_CHROME, _DARK, _WHITE]),
        meta={"width": w},
    )


def push_paddle(rng: np.random.Generator, mount: str) -> PartShape:
    """Paddle hinged along its top edge (water dispenser): pushing its lower part in turns it
    about e1 by a positive angle."""
    w, hgt = _u(rng, 0.06, 0.1), _u(rng, 0.08, 0.14)
    hinge = E3 * 0.02
    mesh = _join(
        _box((w, hgt, 0.01), hinge - E2 * (hgt / 2)),
        _cyl(0.006, hinge - E1 * w / 2, hinge + E1 * w / 2),
    )
    swing = _u(rng, np.radians(15), np.radians(30))
    return PartShape(
        "push_bar",
        "paddle",
        mesh,
        Joint("revolute", E1, hinge, (0.0, 0.6)),
        Grasp(hinge - E2 * (hgt * 0.75) + E3 * 0.005, -E3, E2),
        [Action("push", swing, PUSH)],
        _material(rng, [_DARK, _WHITE]),
        meta={"height": hgt},
    )


def drawer_pull(rng: np.random.Generator, mount: str) -> PartShape:
    """Bar pull on a drawer front: the drawer slides out along +e3."""
    length, standoff = _u(rng, 0.08, 0.18), _u(rng, 0.025, 0.035)
    travel = _u(rng, 0.15, 0.3)
    return PartShape(
        "drawer_pull",
        "bar",
        _bar(length, E1, standoff, 0.008),
        Joint("prismatic", E3, np.zeros(3), (0.0, 0.4)),
        Grasp(E3 * standoff, -E3, E2),
        [Action("open", travel, GRASP)],
        _material(rng, [_CHROME, _DARK]),
        glossy=True,
        meta={"travel": travel},
    )


Builder = Callable[[np.random.Generator, str], PartShape]

#: (family, variant) -> builder; the variant names the geometry that decides the motion.
BUILDERS: dict[tuple[str, str], Builder] = {
    ("knob", "front"): knob,
    ("knob", "top"): knob,
    ("dial", "front"): dial,
    ("lever", "arm_out"): lever_out,
    ("lever", "arm_side"): lever_side,
    ("lever", "slider"): lever_slider,
    ("handle", "door_v"): handle_door_vertical,
    ("handle", "door_h"): handle_door_horizontal,
    ("handle", "lid"): handle_lid,
    ("button", "front"): button,
    ("button", "top"): button,
    ("switch", "front"): switch,
    ("nozzle", "front"): nozzle_front,
    ("nozzle", "top"): nozzle_top,
    ("push_bar", "slide"): push_bar,
    ("push_bar", "paddle"): push_paddle,
    ("drawer_pull", "bar"): drawer_pull,
}

FAMILIES = tuple(sorted({f for f, _ in BUILDERS}))


def build(family: str, variant: str, mount: str, rng: np.random.Generator) -> PartShape:
    """Build one part of ``family``/``variant`` for a ``mount`` face ("front" or "top")."""
    shape = BUILDERS[(family, variant)](rng, mount)
    shape.variant = variant
    return shape
