"""In-memory dataset and the dataset directory format v1 (see docs/dataset-format.md).

A :class:`Dataset` is the one shape that every producer and consumer of Robobarista data shares:
the synthetic generator builds one, ``read_dataset`` loads one from a directory (native v1 or
the original Robobarista layout), ``write_dataset`` writes one deterministically, and the
service maps it to and from SQL rows. Pure files and numpy; no database, no web.

Shapes and units: clouds are ``points (n, 3) float32`` metres in the world frame (z up) and
``colors (n, 3) uint8``; waypoints are the contract array ``(m, 8) float64``
``[g, tx, ty, tz, qx, qy, qz, qw]`` in the part frame (DESIGN.md).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

FORMAT_NAME = "robobarista-dataset"
FORMAT_VERSION = 1
SOURCES = ("crowd", "expert", "seed", "model")
STATUSES = ("pending", "accepted", "rejected", "flagged")
JOINT_TYPES = ("revolute", "prismatic", "fixed")


class DatasetError(ValueError):
    """A dataset directory that cannot be read: names the file (relative) and 1-based line."""

    def __init__(self, path: str, line: int | None, message: str) -> None:
        self.path = path
        self.line = line
        self.message = message
        where = f"{path}:{line}" if line is not None else path
        super().__init__(f"{where}: {message}")


@dataclass
class Cloud:
    """A coloured point cloud: ``points (n, 3) float32`` metres, ``colors (n, 3) uint8``."""

    points: np.ndarray
    colors: np.ndarray


@dataclass
class Articulation:
    """How a part moves: joint type, axis and origin in world coordinates, limits (rad or m)."""

    type: str
    axis: tuple[float, float, float]
    origin: tuple[float, float, float]
    limits: tuple[float, float]


@dataclass
class ObjectRec:
    id: str
    name: str
    category: str
    fold: int
    cloud: str  # relative path of the scene cloud, key into Dataset.clouds
    meta: dict[str, Any] = field(default_factory=dict)


@dataclass
class PartRec:
    id: str
    object: str
    name: str
    label: str | None
    cloud: str  # relative path, key into Dataset.clouds
    origin: tuple[float, float, float]  # part-frame origin, world coordinates (m)
    q: tuple[float, float, float, float]  # part-frame rotation x-y-z-w: p_world = R p_part + o
    articulation: Articulation | None = None
    mesh: str | None = None  # relative path, key into Dataset.meshes
    meta: dict[str, Any] = field(default_factory=dict)


@dataclass
class InstructionRec:
    id: str
    object: str
    manual: str
    manual_title: str
    step: int
    text: str
    part: str


@dataclass
class DemonstrationRec:
    id: str
    instruction: str
    source: str
    worker: str | None
    status: str
    created: str  # ISO 8601 UTC
    waypoints: np.ndarray  # (m, 8) float64, part frame
    meta: dict[str, Any] = field(default_factory=dict)


@dataclass
class Dataset:
    """A whole dataset in memory; ``clouds`` and ``meshes`` are keyed by relative path."""

    name: str
    objects: list[ObjectRec]
    parts: list[PartRec]
    instructions: list[InstructionRec]
    demonstrations: list[DemonstrationRec]
    clouds: dict[str, Cloud]
    meshes: dict[str, bytes] = field(default_factory=dict)
    generator: str = ""
