"""Object categories: a body (a box of plausible size) and the slots where parts can sit.

The categories follow the paper's dataset ("kitchen appliances such as stove, toaster and rice
cooker to urinal, soap dispenser and sink"). Several categories share part families (a lever
on an espresso machine, a flush handle on a urinal, a toaster's slider), so that a motion
learned on one object transfers to another -- the premise of the paper's approach ("Our
Approach": many differently-shaped objects share similarly-operated parts).

A :class:`Slot` fixes a part's family, geometry variant, body face and position range (as a
fraction of the face: ``u`` along the face's right axis, ``v`` along its up axis, both in
-0.5..0.5), the part's display names and purpose phrases for the manual text. The first slot of
each category is always used.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

FACES = ("front", "top", "right", "left")


@dataclass(frozen=True)
class Slot:
    family: str
    variant: str
    face: str
    u: tuple[float, float]
    v: tuple[float, float]
    names: tuple[str, ...]
    purposes: dict[str, tuple[str, ...]] = field(default_factory=dict)
    repeat: int = 1  # how many copies may be placed side by side along u


@dataclass(frozen=True)
class Category:
    key: str
    display: str
    size: tuple[tuple[float, float], tuple[float, float], tuple[float, float]]  # W, D, H (m)
    base: tuple[float, float]  # height of the body's bottom above the floor (m)
    colors: tuple[tuple[float, float, float], ...]
    slots: tuple[Slot, ...]
    parts: tuple[int, int]  # how many parts an object of this category has (inclusive)
    manuals: tuple[str, ...]  # manual titles


_STEEL = (0.6, 0.61, 0.63)
_BLACK = (0.15, 0.15, 0.16)
_WHITE = (0.9, 0.9, 0.88)
_RED = (0.7, 0.12, 0.1)
_CREAM = (0.85, 0.8, 0.68)
_CERAMIC = (0.93, 0.93, 0.95)

CATEGORIES: tuple[Category, ...] = (
    Category(
        "espresso_machine",
        "espresso machine",
        ((0.28, 0.4), (0.3, 0.4), (0.32, 0.45)),
        (0.9, 0.92),
        (_STEEL, _BLACK, _RED),
        (
            Slot(
                "lever",
                "arm_out",
                "front",
                (-0.35, -0.2),
                (0.2, 0.32),
                ("steam lever", "brew lever", "hot water lever"),
                {
                    "down": ("to add hot water", "to start brewing", "to release steam"),
                    "up": ("to stop the water", "to stop brewing"),
                },
            ),
            Slot(
                "nozzle",
                "front",
                "front",
                (0.12, 0.32),
                (-0.15, 0.05),
                ("steam nozzle", "hot water spout", "nozzle"),
                {"hold": ("to get hot water", "to steam the milk", "to fill it")},
            ),
            Slot(
                "knob",
                "front",
                "front",
                (0.0, 0.1),
                (0.3, 0.4),
                ("steam knob", "temperature knob"),
                {"cw": ("to increase the steam",), "ccw": ("to reduce the steam",)},
            ),
            Slot(
                "button",
                "top",
                "top",
                (-0.3, 0.3),
                (-0.4, -0.3),
                ("power button", "start button"),
                {"press": ("to turn on the machine", "to start")},
            ),
        ),
        (2, 4),
        ("Make an espresso", "Get hot water", "Steam milk", "Brew coffee"),
    ),
    Category(
        "microwave",
        "microwave",
        ((0.45, 0.6), (0.35, 0.45), (0.28, 0.36)),
        (0.9, 1.0),
        (_WHITE, _BLACK, _STEEL),
        (
            Slot(
                "handle",
                "door_v",
                "front",
                (0.15, 0.25),
                (-0.05, 0.05),
                ("door handle", "handle"),
                {"open": ("to put the food in", "to take the food out")},
            ),
            Slot(
                "button",
                "front",
                "front",
                (0.36, 0.42),
                (-0.3, 0.3),
                ("start button", "+30s button"),
                {"press": ("to start heating", "to add thirty seconds")},
            ),
            Slot(
                "dial",
                "front",
                "front",
                (0.36, 0.42),
                (0.1, 0.3),
                ("timer dial", "power dial"),
                {"cw": ("to set the time",), "ccw": ("to reduce the time",)},
            ),
        ),
        (1, 3),
        ("Heat food", "Warm up leftovers", "Open the microwave"),
    ),
    Category(
        "stove",
        "stove",
        ((0.55, 0.76), (0.55, 0.65), (0.85, 0.92)),
        (0.0, 0.01),
        (_WHITE, _STEEL, _BLACK),
        (
            Slot(
                "knob",
                "front",
                "front",
                (-0.4, 0.4),
                (0.38, 0.44),
                ("burner knob", "stove knob"),
                {"cw": ("to turn on the burner",), "ccw": ("to turn off the burner",)},
                repeat=4,
            ),
            Slot(
                "handle",
                "door_h",
                "front",
                (-0.05, 0.05),
                (0.12, 0.2),
                ("oven handle", "door handle"),
                {"open": ("to open the oven", "to check the food")},
            ),
            Slot(
                "knob",
                "top",
                "top",
                (-0.4, 0.4),
                (0.35, 0.42),
                ("cooktop knob",),
                {"cw": ("to light the burner",), "ccw": ("to turn off the gas",)},
            ),
        ),
        (1, 4),
        ("Cook on the stove", "Bake in the oven", "Boil water"),
    ),
    Category(
        "sink",
        "sink",
        ((0.5, 0.9), (0.45, 0.55), (0.08, 0.12)),
        (0.82, 0.86),
        (_CERAMIC, _STEEL),
        (
            Slot(
                "nozzle",
                "top",
                "top",
                (-0.05, 0.05),
                (0.3, 0.4),
                ("faucet", "tap", "spout"),
                {"hold": ("to fill the cup with water", "to get some water")},
            ),
            Slot(
                "knob",
                "top",
                "top",
                (-0.3, -0.15),
                (0.3, 0.4),
                ("hot water knob", "left tap knob"),
                {"ccw": ("to turn on the hot water",), "cw": ("to turn off the hot water",)},
            ),
            Slot(
                "knob",
                "top",
                "top",
                (0.15, 0.3),
                (0.3, 0.4),
                ("cold water knob", "right tap knob"),
                {"ccw": ("to turn on the cold water",), "cw": ("to turn off the cold water",)},
            ),
        ),
        (1, 3),
        ("Wash your hands", "Get a glass of water", "Rinse a cup"),
    ),
    Category(
        "toaster",
        "toaster",
        ((0.25, 0.35), (0.15, 0.22), (0.18, 0.22)),
        (0.9, 0.92),
        (_STEEL, _RED, _WHITE, _CREAM),
        (
            Slot(
                "dial",
                "front",
                "front",
                (-0.3, -0.2),
                (-0.15, 0.0),
                ("browning dial", "dial"),
                {"cw": ("to make the toast darker",), "ccw": ("to make the toast lighter",)},
            ),
            Slot(
                "lever",
                "slider",
                "front",
                (0.25, 0.35),
                (0.15, 0.25),
                ("toaster lever", "lever"),
                {"down": ("to start toasting", "to lower the bread")},
            ),
            Slot(
                "button",
                "front",
                "front",
                (0.25, 0.35),
                (-0.3, -0.2),
                ("cancel button",),
                {"press": ("to stop toasting", "to pop up the toast")},
            ),
        ),
        (1, 3),
        ("Toast bread", "Make toast"),
    ),
    Category(
        "rice_cooker",
        "rice cooker",
        ((0.25, 0.32), (0.25, 0.32), (0.22, 0.3)),
        (0.9, 0.92),
        (_WHITE, _CREAM, _BLACK),
        (
            Slot(
                "switch",
                "front",
                "front",
                (-0.1, 0.1),
                (-0.2, -0.05),
                ("cook switch", "switch"),
                {"up": ("to start cooking",), "down": ("to keep it warm",)},
            ),
            Slot(
                "handle",
                "lid",
                "top",
                (-0.05, 0.05),
                (-0.45, -0.42),
                ("lid handle", "lid latch"),
                {"open": ("to add the rice", "to check the rice")},
            ),
            Slot(
                "button",
                "front",
                "front",
                (0.2, 0.3),
                (0.1, 0.25),
                ("lid release button",),
                {"press": ("to release the lid",)},
            ),
        ),
        (1, 3),
        ("Cook rice", "Open the rice cooker"),
    ),
    Category(
        "vending_machine",
        "vending machine",
        ((0.7, 0.9), (0.6, 0.8), (1.6, 1.85)),
        (0.0, 0.01),
        (_RED, _BLACK, _STEEL),
        (
            Slot(
                "button",
                "front",
                "front",
                (0.3, 0.42),
                (0.0, 0.2),
                ("selection button", "drink button"),
                {"press": ("to choose a drink", "to buy a snack")},
                repeat=3,
            ),
            Slot(
                "push_bar",
                "slide",
                "front",
                (-0.1, 0.1),
                (-0.38, -0.32),
                ("delivery flap", "push bar"),
                {"push": ("to take the drink out",)},
            ),
        ),
        (1, 3),
        ("Buy a drink", "Get a snack"),
    ),
    Category(
        "water_dispenser",
        "water dispenser",
        ((0.3, 0.38), (0.3, 0.38), (0.9, 1.1)),
        (0.0, 0.01),
        (_WHITE, _STEEL),
        (
            Slot(
                "push_bar",
                "paddle",
                "front",
                (-0.05, 0.05),
                (0.1, 0.2),
                ("water paddle", "push lever"),
                {"push": ("to dispense water", "to fill the glass")},
            ),
            Slot(
                "nozzle",
                "front",
                "front",
                (0.15, 0.3),
                (0.2, 0.3),
                ("water spout", "tap", "nozzle"),
                {"hold": ("to get cold water", "to catch the water")},
            ),
            Slot(
                "switch",
                "front",
                "front",
                (-0.3, -0.15),
                (0.3, 0.4),
                ("hot water switch", "switch"),
                {"up": ("to heat the water",), "down": ("to stop heating",)},
            ),
        ),
        (1, 3),
        ("Get a glass of water", "Fill a bottle"),
    ),
    Category(
        "cabinet",
        "cabinet",
        ((0.45, 0.9), (0.4, 0.6), (0.7, 0.9)),
        (0.0, 0.01),
        (_CREAM, _WHITE, (0.45, 0.3, 0.2)),
        (
            Slot(
                "drawer_pull",
                "bar",
                "front",
                (-0.05, 0.05),
                (0.3, 0.4),
                ("drawer handle", "drawer pull"),
                {"open": ("to get a spoon", "to take out the towels")},
            ),
            Slot(
                "drawer_pull",
                "bar",
                "front",
                (-0.05, 0.05),
                (0.05, 0.15),
                ("lower drawer handle",),
                {"open": ("to put the plates away",)},
            ),
            Slot(
                "handle",
                "door_v",
                "front",
                (0.3, 0.4),
                (-0.3, -0.15),
                ("cabinet door handle",),
                {"open": ("to take out a pot",)},
            ),
        ),
        (1, 3),
        ("Get a spoon", "Put away the dishes", "Find a towel"),
    ),
    Category(
        "urinal",
        "urinal",
        ((0.35, 0.45), (0.3, 0.4), (0.5, 0.7)),
        (0.45, 0.55),
        (_CERAMIC,),
        (
            Slot(
                "lever",
                "arm_side",
                "front",
                (-0.1, 0.1),
                (0.42, 0.48),
                ("flush handle", "flush lever"),
                {"down": ("to flush", "to flush the urinal")},
            ),
            Slot(
                "button",
                "top",
                "top",
                (-0.1, 0.1),
                (0.2, 0.35),
                ("flush button",),
                {"press": ("to flush",)},
            ),
        ),
        (1, 2),
        ("Flush the urinal", "Use the urinal"),
    ),
    Category(
        "toilet",
        "toilet",
        ((0.38, 0.48), (0.2, 0.26), (0.35, 0.45)),
        (0.4, 0.45),
        (_CERAMIC,),
        (
            Slot(
                "lever",
                "arm_side",
                "front",
                (-0.4, -0.25),
                (0.3, 0.4),
                ("tank lever", "flush handle"),
                {"down": ("to flush the toilet", "to flush")},
            ),
            Slot(
                "handle",
                "lid",
                "top",
                (-0.05, 0.05),
                (-0.45, -0.4),
                ("tank lid handle", "lid handle"),
                {"open": ("to look inside the tank",)},
            ),
        ),
        (1, 2),
        ("Flush the toilet", "Fix the toilet"),
    ),
    Category(
        "soap_dispenser",
        "soap dispenser",
        ((0.1, 0.15), (0.08, 0.12), (0.18, 0.25)),
        (1.0, 1.1),
        (_WHITE, _STEEL, _BLACK),
        (
            Slot(
                "push_bar",
                "paddle",
                "front",
                (-0.02, 0.02),
                (0.0, 0.1),
                ("push plate", "push bar"),
                {"push": ("to get soap", "to dispense soap")},
            ),
            Slot(
                "nozzle",
                "front",
                "front",
                (-0.02, 0.02),
                (-0.45, -0.4),
                ("soap nozzle", "spout"),
                {"hold": ("to catch the soap",)},
            ),
        ),
        (1, 2),
        ("Wash your hands", "Get soap"),
    ),
    Category(
        "refrigerator",
        "refrigerator",
        ((0.6, 0.8), (0.6, 0.7), (1.5, 1.8)),
        (0.0, 0.01),
        (_WHITE, _STEEL, _BLACK),
        (
            Slot(
                "handle",
                "door_v",
                "front",
                (0.3, 0.4),
                (0.05, 0.2),
                ("fridge handle", "door handle"),
                {"open": ("to get the milk", "to put the food away")},
            ),
            Slot(
                "push_bar",
                "paddle",
                "front",
                (-0.3, -0.2),
                (0.1, 0.15),
                ("ice paddle", "water lever"),
                {"push": ("to get ice", "to get water")},
            ),
            Slot(
                "drawer_pull",
                "bar",
                "front",
                (-0.05, 0.05),
                (-0.4, -0.35),
                ("freezer drawer handle",),
                {"open": ("to take out the ice cream",)},
            ),
        ),
        (1, 3),
        ("Get a cold drink", "Put away groceries", "Get some ice"),
    ),
    Category(
        "power_supply",
        "DC power supply",
        ((0.2, 0.3), (0.25, 0.35), (0.1, 0.16)),
        (0.9, 0.92),
        (_STEEL, _BLACK, _CREAM),
        (
            Slot(
                "knob",
                "front",
                "front",
                (-0.3, 0.0),
                (0.0, 0.2),
                ("voltage knob", "current knob"),
                {"cw": ("to raise the voltage",), "ccw": ("to lower the voltage",)},
                repeat=2,
            ),
            Slot(
                "switch",
                "front",
                "front",
                (0.25, 0.35),
                (-0.2, 0.0),
                ("power switch",),
                {"up": ("to turn it on",), "down": ("to turn it off",)},
            ),
            Slot(
                "button",
                "front",
                "front",
                (0.25, 0.35),
                (0.15, 0.3),
                ("output button",),
                {"press": ("to enable the output",)},
            ),
        ),
        (1, 3),
        ("Set the voltage", "Power up the circuit"),
    ),
    Category(
        "slow_cooker",
        "slow cooker",
        ((0.3, 0.4), (0.25, 0.3), (0.22, 0.28)),
        (0.9, 0.92),
        (_BLACK, _STEEL, _CREAM),
        (
            Slot(
                "dial",
                "front",
                "front",
                (-0.1, 0.1),
                (-0.25, -0.1),
                ("temperature dial", "dial"),
                {"cw": ("to set it to high",), "ccw": ("to set it to low",)},
            ),
            Slot(
                "handle",
                "lid",
                "top",
                (-0.05, 0.05),
                (-0.45, -0.4),
                ("lid handle",),
                {"open": ("to stir the stew",)},
            ),
        ),
        (1, 2),
        ("Cook a stew", "Check the food"),
    ),
    Category(
        "coffee_maker",
        "coffee maker",
        ((0.2, 0.3), (0.22, 0.3), (0.3, 0.4)),
        (0.9, 0.92),
        (_BLACK, _STEEL, _WHITE),
        (
            Slot(
                "button",
                "top",
                "top",
                (-0.3, 0.3),
                (-0.35, -0.2),
                ("brew button", "power button"),
                {"press": ("to start the coffee", "to brew")},
            ),
            Slot(
                "handle",
                "lid",
                "top",
                (-0.05, 0.05),
                (0.0, 0.1),
                ("water lid handle",),
                {"open": ("to add water",)},
            ),
            Slot(
                "nozzle",
                "front",
                "front",
                (-0.05, 0.05),
                (-0.05, 0.05),
                ("coffee spout", "nozzle"),
                {"hold": ("to catch the coffee",)},
            ),
        ),
        (1, 3),
        ("Brew coffee", "Make a cup of coffee"),
    ),
)

BY_KEY = {c.key: c for c in CATEGORIES}

#: Categories whose first slot together covers every family; the generator starts with them.
COVERAGE_FIRST = (
    "espresso_machine",
    "microwave",
    "stove",
    "sink",
    "toaster",
    "rice_cooker",
    "vending_machine",
    "water_dispenser",
    "cabinet",
    "urinal",
)


def face_frame(face: str, size: np.ndarray, u: float, v: float) -> tuple[np.ndarray, np.ndarray]:
    """Mount frame on a body face in object coordinates (body centred on x = y = 0, bottom on
    z = 0, extents ``size`` = W, D, H; the front faces -y). Returns (rotation (3, 3) with columns
    e1, e2, e3, origin (3,))."""
    w, d, h = size
    x, y, z = np.eye(3)
    if face == "front":
        return np.stack([x, z, -y], axis=1), np.array([u * w, -d / 2, h / 2 + v * h])
    if face == "top":
        return np.stack([x, y, z], axis=1), np.array([u * w, v * d, h])
    if face == "right":
        return np.stack([y, z, x], axis=1), np.array([w / 2, u * d, h / 2 + v * h])
    if face == "left":
        return np.stack([-y, z, -x], axis=1), np.array([-w / 2, -u * d, h / 2 + v * h])
    raise ValueError(f"unknown face {face!r}")
