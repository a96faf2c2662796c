"""What the generator keeps about each built object, part and instruction while it assembles a
dataset (the geometry and tasks that the records in ml/dataset.py do not carry)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import trimesh

from ml.dataset import Cloud, InstructionRec, ObjectRec, PartRec
from ml.synthetic.geometry import Pose
from ml.synthetic.motions import Task
from ml.synthetic.objects import Category, Slot
from ml.synthetic.shapes import PartShape


@dataclass
class BuiltPart:
    """A part as built: its record, shape and slot, where it is mounted, its scan and frame."""

    rec: PartRec
    shape: PartShape
    slot: Slot
    mount: Pose  # mount frame -> world
    cloud: Cloud  # the scanned part (world)
    frame_origin: np.ndarray
    frame_q: np.ndarray
    mesh_world: trimesh.Trimesh


@dataclass
class BuiltObject:
    """An object as built: its record, category, scene cloud and parts."""

    rec: ObjectRec
    category: Category
    cloud: Cloud | None = None  # scene cloud (world)
    parts: list[BuiltPart] = field(default_factory=list)


@dataclass
class BuiltInstruction:
    """An instruction with the part it acts on, the chosen action and its world-frame task."""

    rec: InstructionRec
    part: BuiltPart
    action_index: int
    task: Task
    object_index: int
