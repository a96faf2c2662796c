"""Minibatch loop pieces shared by the stages: AdaDelta, batches, the progress bar.

The paper back-propagates "the average cost of each minibatch ... using the AdaDelta
algorithm" (Zeiler 2012); :func:`optimizer` builds it from :class:`TrainConfig`.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from contextlib import contextmanager

import numpy as np
import torch
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

from ml.training.config import TrainConfig


def optimizer(
    params: Iterable[torch.Tensor], cfg: TrainConfig, lr: float | None = None
) -> torch.optim.Optimizer:
    return torch.optim.Adadelta(
        list(params),
        lr=cfg.lr if lr is None else lr,
        rho=cfg.rho,
        eps=cfg.eps,
        weight_decay=cfg.weight_decay,
        foreach=True,
    )


def minibatches(n: int, batch: int, rng: np.random.Generator) -> Iterator[np.ndarray]:
    """A fresh random permutation of ``range(n)`` cut into batches of ``batch``."""
    order = rng.permutation(n)
    for start in range(0, n, batch):
        yield order[start : start + batch]


class Bar:
    """A rich progress bar showing the stage and its current loss; silent when ``quiet``."""

    def __init__(self, progress: Progress | None) -> None:
        self._progress = progress

    def stage(self, name: str, total: int) -> StageBar:
        return StageBar(self._progress, name, total)


class StageBar:
    def __init__(self, progress: Progress | None, name: str, total: int) -> None:
        self._progress = progress
        self._name = name
        self._task = progress.add_task(name, total=total, loss="") if progress else None

    def advance(self, loss: float, extra: str = "") -> None:
        if self._progress is not None and self._task is not None:
            text = f"loss {loss:.4f}" + (f"  {extra}" if extra else "")
            self._progress.update(self._task, advance=1, loss=text)

    def finish(self) -> None:
        if self._progress is not None and self._task is not None:
            self._progress.update(self._task, visible=False)


@contextmanager
def progress_bar(quiet: bool) -> Iterator[Bar]:
    if quiet:
        yield Bar(None)
        return
    columns = (
        TextColumn("{task.description}"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total}"),
        TextColumn("{task.fields[loss]}"),
        TimeElapsedColumn(),
    )
    with Progress(*columns, transient=True) as progress:
        yield Bar(progress)
