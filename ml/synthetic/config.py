"""The generator's knobs (docs/synthetic.md "Knobs")."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class SyntheticConfig:
    """What :func:`generate` makes (counts, sizes in points, probabilities in 0..1)."""

    n_objects: int = 40
    seed: int = 0
    noise_fraction: float = 1 / 3  # share of crowd demonstrations that are noisy (exact)
    crowd_per_instruction: tuple[int, int] = (3, 8)  # inclusive range per instruction
    folds: int = 5  # cross-validation folds, split by object
    points_per_part: int = 800  # points of a medium part (~60 cm^2 of surface)
    scene_points: int = 40_000  # points of each object's scene cloud
    n_parts: int | None = None  # exact total of parts (default: random per category)
    n_instructions: int | None = None  # exact total of instructions
    n_crowd: int | None = None  # exact total of crowd demonstrations
    n_workers: int | None = None  # crowd workers (default: one per ~17 demonstrations)
    second_instruction: float = 0.15  # chance that a part gets a second, different action
    meshes: bool = True  # a .glb mesh for every articulated part

    def __post_init__(self) -> None:
        lo, hi = self.crowd_per_instruction
        if self.n_objects < 1:
            raise ValueError("n_objects must be >= 1")
        if not 0 <= lo <= hi:
            raise ValueError("crowd_per_instruction must be (lo, hi) with 0 <= lo <= hi")
        if not 0.0 <= self.noise_fraction <= 1.0:
            raise ValueError("noise_fraction must lie in 0..1")
        if self.folds < 1 or self.points_per_part < 20 or self.scene_points < 100:
            raise ValueError("folds >= 1, points_per_part >= 20 and scene_points >= 100")
