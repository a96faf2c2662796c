"""Instruction text for the synthetic manuals (paper "Robobarista Dataset": free-form natural
language instructions grouped into manuals).

The text is built so that neither language nor shape alone decides the motion:

* synonyms: nouns ("nozzle" / "spout" / "tap"; "lever" / "handle" / "arm"), verbs ("turn" /
  "rotate" / "twist"; "push" / "press"; "pull" / "open") and directions ("clockwise" / "to the
  right") vary from step to step;
* the same words need different motions for different geometry: "Turn the knob clockwise" is a
  twist about the horizontal face normal for a knob on a front panel and about the vertical for
  a cooktop or faucet knob; "Pull the handle" swings a door about a vertical hinge, lowers an
  oven door about a horizontal one, lifts a lid, or slides a drawer straight out; "Push down the
  lever" swings an espresso lever about its hub but slides a toaster lever in its slot;
* the same part needs different motions for different words ("clockwise" versus
  "counterclockwise", "up" versus "down").

:func:`instruction_text` draws one phrasing; :func:`manual_title` names a manual.
"""

from __future__ import annotations

import numpy as np

NOUNS: dict[str, tuple[str, ...]] = {
    "knob": ("knob", "control knob", "knob"),
    "dial": ("dial", "selector", "knob"),
    "lever": ("lever", "handle", "arm"),
    "handle": ("handle", "door handle", "grip"),
    "button": ("button", "key"),
    "switch": ("switch", "toggle", "toggle switch"),
    "nozzle": ("nozzle", "spout", "tap"),
    "push_bar": ("bar", "paddle", "plate"),
    "drawer_pull": ("drawer handle", "handle", "pull"),
}

_TURN = ("Turn", "Rotate", "Twist")
_DIRECTIONS = {
    "cw": ("clockwise", "to the right"),
    "ccw": ("counterclockwise", "anticlockwise", "to the left"),
}

# (family, action) -> templates with {noun}, {verb}, {dir}, {thing}
TEMPLATES: dict[tuple[str, str], tuple[str, ...]] = {
    ("knob", "cw"): (
        "{verb} the {noun} {dir}",
        "{verb} the {noun} {dir}",
        "Give the {noun} a twist {dir}",
    ),
    ("knob", "ccw"): (
        "{verb} the {noun} {dir}",
        "{verb} the {noun} {dir}",
        "Give the {noun} a twist {dir}",
    ),
    ("dial", "cw"): ("{verb} the {noun} {dir}", "Set the {noun} by turning it {dir}"),
    ("dial", "ccw"): ("{verb} the {noun} {dir}", "Set the {noun} by turning it {dir}"),
    ("lever", "down"): (
        "Push down on the {noun}",
        "Pull the {noun} down",
        "Press the {noun} down",
        "Push the {noun} all the way down",
    ),
    ("lever", "up"): ("Lift the {noun}", "Push the {noun} up", "Raise the {noun}"),
    ("handle", "open"): (
        "Pull the {noun} to open the {thing}",
        "Open the {thing} using the {noun}",
        "Grab the {noun} and open the {thing}",
    ),
    ("button", "press"): ("Press the {noun}", "Push the {noun}", "Push down the {noun}"),
    ("switch", "up"): ("Flip the {noun} up", "Push the {noun} up", "Toggle the {noun} up"),
    ("switch", "down"): ("Flip the {noun} down", "Push the {noun} down", "Toggle the {noun} down"),
    ("nozzle", "hold"): (
        "Hold the cup under the {noun}",
        "Place a cup under the {noun}",
        "Put your cup beneath the {noun}",
        "Hold a mug below the {noun}",
    ),
    ("push_bar", "push"): ("Push the {noun}", "Press the {noun}", "Push in the {noun}"),
    ("drawer_pull", "open"): (
        "Pull the {noun} to open the drawer",
        "Open the drawer with the {noun}",
        "Pull out the drawer by its {noun}",
    ),
}

_THING = {"door_v": "door", "door_h": "door", "lid": "lid"}


def instruction_text(
    family: str,
    variant: str,
    action: str,
    part_name: str,
    purposes: tuple[str, ...],
    rng: np.random.Generator,
) -> str:
    """One instruction for ``action`` on a part; uses the part's own name half of the time and
    a family synonym otherwise, and appends a purpose phrase ("to add hot water") when given."""
    if rng.random() < 0.5:
        noun = part_name
    else:
        options = NOUNS[family]
        noun = options[int(rng.integers(len(options)))]
    templates = TEMPLATES[(family, action)]
    template = templates[int(rng.integers(len(templates)))]
    dirs = _DIRECTIONS.get(action, ("",))
    text = template.format(
        noun=noun,
        verb=_TURN[int(rng.integers(len(_TURN)))],
        dir=dirs[int(rng.integers(len(dirs)))],
        thing=_THING.get(variant, "door"),
    )
    if purposes and rng.random() < 0.7:
        text = f"{text} {purposes[int(rng.integers(len(purposes)))]}"
    return text[0].upper() + text[1:] + ("." if rng.random() < 0.3 else "")


def manual_title(titles: tuple[str, ...], used: set[str], rng: np.random.Generator) -> str:
    """A title from ``titles`` not yet in ``used`` (numbered when all are taken)."""
    free = [t for t in titles if t not in used]
    if free:
        return free[int(rng.integers(len(free)))]
    base = titles[int(rng.integers(len(titles)))]
    k = 2
    while f"{base} ({k})" in used:
        k += 1
    return f"{base} ({k})"
