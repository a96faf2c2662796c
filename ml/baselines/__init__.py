"""Every row of the paper's Table 1 as a model name (issue 4, item 8).

``REGISTRY`` maps a name to a factory returning a fresh, unfitted model that implements
``ml.evaluate.Model``; the baselines live here, one module per family, and the variants of our
deep multimodal embedding (``ours``, ``ours_no_pretraining``, ``ours_sda``,
``ours_no_noise_handling``, ``ours_experts``, ``lmnn``) come from ``ml.train.VARIANTS``.
``TABLE_ORDER`` is the row order of the paper's Table 1. docs/models.md describes every row.
"""

from __future__ import annotations

import importlib.util
from collections.abc import Callable
from typing import Any

from ml.baselines.chance import ChanceModel
from ml.baselines.deep import DeepScoringModel
from ml.baselines.part_classifier import PartClassifierModel
from ml.baselines.ssvm import StructuredSVMModel
from ml.baselines.tasksim import TaskSimilarityModel

TABLE_ORDER = (
    "chance",
    "part_classifier",
    "ssvm",
    "lssvm_kinematic",
    "tasksim_random",
    "tasksim_weights",
    "deep_no_embedding",
    "deep_no_embedding_noise",
    "deep_multimodal_no_embedding",
    "deep_multimodal_no_embedding_noise",
    "lmnn",
    "ours_no_pretraining",
    "ours_sda",
    "ours_no_noise_handling",
    "ours_experts",
    "ours",
)

BASELINES: dict[str, Callable[[], Any]] = {
    "chance": ChanceModel,
    "part_classifier": PartClassifierModel,
    "ssvm": lambda: StructuredSVMModel(latent=False),
    "lssvm_kinematic": lambda: StructuredSVMModel(latent=True),
    "tasksim_random": lambda: TaskSimilarityModel(weights=False),
    "tasksim_weights": lambda: TaskSimilarityModel(weights=True),
    "deep_no_embedding": lambda: DeepScoringModel(multimodal=False, noise_handling=False),
    "deep_no_embedding_noise": lambda: DeepScoringModel(multimodal=False, noise_handling=True),
    "deep_multimodal_no_embedding": lambda: DeepScoringModel(multimodal=True, noise_handling=False),
    "deep_multimodal_no_embedding_noise": lambda: DeepScoringModel(
        multimodal=True, noise_handling=True
    ),
}


def _variants() -> dict[str, Callable[[], Any]]:
    """``ml.train.VARIANTS`` when that module exists (it is written alongside this package)."""
    if importlib.util.find_spec("ml.train") is None:
        return {}
    from ml.train import VARIANTS

    return dict(VARIANTS)


def registry() -> dict[str, Callable[[], Any]]:
    """All model names -> factories, in Table 1 order (unknown extras appended)."""
    merged = {**BASELINES, **_variants()}
    ordered = {name: merged[name] for name in TABLE_ORDER if name in merged}
    ordered.update({k: v for k, v in merged.items() if k not in ordered})
    return ordered


REGISTRY: dict[str, Callable[[], Any]] = registry()


def select(spec: str) -> dict[str, Callable[[], Any]]:
    """``"all"`` or a comma-separated list of names -> factories; ValueError naming unknowns."""
    reg = registry()
    if spec.strip() == "all":
        return reg
    names = [n.strip() for n in spec.split(",") if n.strip()]
    if not names:
        raise ValueError("no model named; use 'all' or a comma-separated list")
    unknown = [n for n in names if n not in reg]
    if unknown:
        raise ValueError(f"unknown model(s) {', '.join(unknown)}; known: {', '.join(reg)}")
    return {n: reg[n] for n in names}
