"""k-fold cross-validation by object, as in the paper's Table 1 ("Results and Discussions").

Every model sees the same splits: the test tasks of fold ``f`` are the tasks whose
``task_fold`` is ``f`` (the bundle's folds are object folds, so no test object is ever seen in
training); the training tasks are the tasks of all other folds that have at least one
demonstration. A model is fitted on the training tasks (it holds out 10 % of them itself for
early stopping, paper: "All models which required hyper-parameter tuning used 10% of the
training data as the validation set") and predicts, for every test task, one demonstration of a
training task (the trajectory it transfers); both calls get the bundle with the words that no
training instruction uses zeroed (:func:`fold_view`: the vocabulary is the training
instructions', unknown words are ignored). That demonstration is scored with DTW-MT against
the test task's ground truth (:func:`ml.metrics.ground_truth`).

Bad input is refused before any model trains: a fold with no task to score, a fold with no
training task, a fold whose training instructions use no word of ``L`` (empty vocabulary),
fewer folds in the bundle than asked. A model that needs a bundle key that is
missing (its ``requires``) or whose ``unsupported(bundle)`` gives a reason is reported as
skipped with that reason; the other rows still run.

Output, :meth:`Evaluation.to_json` (issue 4, item 7)::

    {"ground_truth": {...}, "folds": k, "n_tasks": ..., "n_demos": ...,
     "models": {NAME: {"accuracy": {"mean", "std"}, "dtw_mt_per_instruction": {"mean", "std"},
                       "dtw_mt_per_manual": {"mean", "std"} | null,
                       "curve": [[threshold, accuracy], ...], "per_fold": [...], "seconds": s}
                | {"skipped": "reason"}}}
"""

from __future__ import annotations

import copy
import sys
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from ml import metrics


class Model(Protocol):
    """What every row of Table 1 implements (PLAN.md, "Learning model interface")."""

    name: str
    requires: frozenset[str]

    def fit(self, bundle: Any, train_tasks: np.ndarray, *, seed: int) -> None: ...

    def predict(self, bundle: Any, test_tasks: np.ndarray) -> np.ndarray: ...


ModelFactory = Callable[[], Model]

REQUIREMENT_EXPERTS = "expert_demos"
"""Pseudo-key a model may list in ``requires``: the bundle has ``demo_source`` with an expert."""


class ModelFailed(ValueError):
    """A model raised while it was fitted or predicted (not bad input: the bundle passed every
    check). ``name`` is the row, ``__cause__`` the original exception; the message keeps the
    original's so that callers matching on it still can."""

    def __init__(self, name: str, exc: BaseException) -> None:
        super().__init__(f"model {name!r} failed: {type(exc).__name__}: {exc}")
        self.name = name


def skip_reason(model: Any, bundle: Any) -> str | None:
    """Why ``model`` cannot run on ``bundle`` (None when it can).

    Checks each key of ``model.requires`` is a non-empty attribute of the bundle (the pseudo
    key ``expert_demos`` needs ``demo_source`` with at least one expert), then asks the model's
    own optional ``unsupported(bundle) -> str | None``.
    """
    missing = []
    for key in sorted(getattr(model, "requires", frozenset())):
        if key == REQUIREMENT_EXPERTS:
            src = getattr(bundle, "demo_source", None)
            if src is None or not np.any(np.asarray(src) == metrics.EXPERT):
                missing.append("expert demonstrations (demo_source == 1)")
            continue
        value = getattr(bundle, key, None)
        if value is None or len(np.asarray(value)) == 0:
            missing.append(key)
    if missing:
        return "bundle lacks " + ", ".join(missing)
    check = getattr(model, "unsupported", None)
    return check(bundle) if callable(check) else None


@dataclass(frozen=True)
class Split:
    """One fold: the tasks a model is fitted on and the tasks it is scored on."""

    fold: int
    train_tasks: np.ndarray  # (n_train,) int64
    test_tasks: np.ndarray  # (n_test,) int64, each with a ground truth


def make_splits(bundle: Any, truth: metrics.GroundTruth, folds: int | None = None) -> list[Split]:
    """Object-fold splits of ``bundle`` (``task_fold``), merged down to ``folds`` if asked.

    With more distinct ``task_fold`` values than ``folds``, the sorted fold ids are dealt round
    robin into ``folds`` groups (fold id rank modulo ``folds``), which keeps objects whole.
    Raises ValueError, before any model is fitted, when a fold has no task to score, no task
    to train on, or training instructions without a single word of ``L`` (an empty vocabulary
    for that fit: the language input would carry nothing, and our models refuse to train).
    """
    task_fold = np.asarray(bundle.task_fold, dtype=np.int64)
    demo_task = np.asarray(bundle.demo_task, dtype=np.int64)
    n_tasks = len(task_fold)
    ids = np.unique(task_fold)
    if folds is None:
        folds = len(ids)
    if folds < 2:
        raise ValueError(f"cross-validation needs at least 2 folds, got {folds}")
    if folds > len(ids):
        raise ValueError(
            f"asked for {folds} folds but the bundle's task_fold has only {len(ids)} distinct "
            f"values ({', '.join(map(str, ids))})"
        )
    group = np.searchsorted(ids, task_fold) % folds
    lang = None if getattr(bundle, "L", None) is None else np.asarray(bundle.L)
    has_demo = np.bincount(demo_task, minlength=n_tasks)[:n_tasks] > 0
    scorable = truth.demo >= 0
    splits = []
    for f in range(folds):
        test = np.flatnonzero((group == f) & scorable)
        train = np.flatnonzero((group != f) & has_demo)
        members = ids[np.arange(len(ids)) % folds == f]
        if len(test) == 0:
            raise ValueError(
                f"fold {f} (task_fold {', '.join(map(str, members))}) has no task to score: "
                "none of its tasks has a demonstration"
            )
        if len(train) == 0:
            raise ValueError(f"fold {f} has no training task with a demonstration")
        if lang is not None and not np.any(lang[train] != 0):
            raise ValueError(
                f"fold {f}: empty vocabulary, its training instructions use no word of L "
                "(every L row of its training tasks is zero)"
            )
        splits.append(Split(fold=f, train_tasks=train, test_tasks=test))
    return splits


def fold_view(bundle: Any, train_tasks: np.ndarray) -> Any:
    """The bundle as a fit on ``train_tasks`` must see it: words no training instruction uses
    are unknown.

    The paper's bag of words is over a vocabulary of the *training* instructions ("Data
    Pre-processing"), so a word that only test instructions use is ignored. A bundle's ``L``
    carries one vocabulary for all its tasks; this zeroes, in every row, each column of ``L``
    (n_tasks, Nl) that is zero on all of ``train_tasks``, which is the same as encoding with the
    training-fitted vocabulary (the column count stays, so models size their inputs from the
    bundle as before). Everything else, the demo-distance cache included, is shared with
    ``bundle`` (a shallow copy); the bundle itself is returned when no column is unseen.
    """
    lang = getattr(bundle, "L", None)
    if lang is None:
        return bundle
    lang = np.asarray(lang)
    seen = (lang[np.asarray(train_tasks, dtype=np.int64)] != 0).any(axis=0)  # (Nl,)
    if seen.all():
        return bundle
    view = copy.copy(bundle)
    view.L = np.where(seen[None, :], lang, 0).astype(lang.dtype)
    return view


@dataclass
class Evaluation:
    """Result of :func:`cross_validate`; ``fold_models`` keeps each model fitted on fold 0."""

    result: dict[str, Any]
    splits: list[Split]
    fold_models: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        return self.result


def _check_prediction(name: str, pred: Any, split: Split, demo_task: np.ndarray) -> np.ndarray:
    pred = np.asarray(pred)
    if pred.shape != (len(split.test_tasks),) or not np.issubdtype(pred.dtype, np.integer):
        raise ValueError(
            f"model {name!r} returned predictions of shape {pred.shape} and dtype {pred.dtype}; "
            f"expected ({len(split.test_tasks)},) integer demonstration indices"
        )
    if np.any(pred < 0) or np.any(pred >= len(demo_task)):
        raise ValueError(f"model {name!r} predicted a demonstration index out of range")
    if not np.all(np.isin(demo_task[pred], split.train_tasks)):
        raise ValueError(
            f"model {name!r} predicted a demonstration of a task outside the training folds"
        )
    return pred.astype(np.int64)


@contextmanager
def fit_threads(bundle: Any, n: int) -> Iterator[None]:
    """Run the block (the fits of an evaluation) on ``n`` CPU threads, then restore them.

    ``bundle``'s all-pairs DTW-MT is computed first, on every core, and numba's parallel layer
    (OpenMP) is started before the limit: threadpoolctl only limits the runtimes loaded when it
    is entered (numpy's and SciPy's OpenBLAS, OpenMP). Some baselines give different results on
    different thread counts (``ssvm`` and ``lssvm_kinematic`` by several points on the
    paper-sized benchmark), so a repeatable run needs every runtime limited.
    """
    import numba
    import torch
    from threadpoolctl import threadpool_limits

    bundle.demo_distances()
    before_torch, before_numba = torch.get_num_threads(), numba.get_num_threads()
    torch.set_num_threads(n)
    numba.set_num_threads(min(n, numba.config.NUMBA_NUM_THREADS))  # type: ignore[attr-defined]
    try:
        with threadpool_limits(n):
            yield
    finally:
        torch.set_num_threads(before_torch)
        numba.set_num_threads(before_numba)


def cross_validate(
    bundle: Any,
    models: Mapping[str, ModelFactory],
    *,
    folds: int | None = None,
    seed: int = 0,
    keep_fold_models: Sequence[str] = (),
    keep_going: bool = False,
    log: Callable[[str], None] | None = None,
) -> Evaluation:
    """Cross-validate every model in ``models`` (name -> factory) on ``bundle``.

    ``seed + fold`` seeds each fit. ``keep_fold_models`` names models whose fold-0 fit is kept
    (for the report's t-SNE figures). With ``keep_going`` a model that raises is reported as
    ``{"error": message}`` instead of stopping the run; without it the first failure stops the
    run as :class:`ModelFailed`. ``log`` receives progress lines.
    """
    say = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
    if not models:
        raise ValueError("no model to evaluate")
    demo_task = np.asarray(bundle.demo_task, dtype=np.int64)
    dense = metrics.dense_trajectories(bundle)
    truth = metrics.ground_truth(bundle, dense)
    splits = make_splits(bundle, truth, folds)
    views = {s.fold: fold_view(bundle, s.train_tasks) for s in splits}
    manuals = getattr(bundle, "task_manual", None)
    manuals = None if manuals is None else np.asarray(manuals)

    out: dict[str, Any] = {}
    kept: dict[str, Any] = {}
    for name, factory in models.items():
        probe = factory()
        reason = skip_reason(probe, bundle)
        if reason is not None:
            say(f"{name}: skipped ({reason})")
            out[name] = {"skipped": reason}
            continue
        per_fold: list[dict[str, Any]] = []
        started = time.perf_counter()
        try:
            for split in splits:
                model = probe if split.fold == 0 else factory()
                t0 = time.perf_counter()
                view = views[split.fold]
                model.fit(view, split.train_tasks, seed=seed + split.fold)
                t1 = time.perf_counter()
                pred = _check_prediction(
                    name, model.predict(view, split.test_tasks), split, demo_task
                )
                t2 = time.perf_counter()
                values = metrics.score(pred, truth.demo[split.test_tasks], dense)
                fold_manuals = None if manuals is None else manuals[split.test_tasks]
                summary = metrics.summarize(values, fold_manuals)
                summary.update(fold=split.fold, fit_s=t1 - t0, predict_s=t2 - t1)
                per_fold.append(summary)
                say(
                    f"{name}: fold {split.fold} accuracy {summary['accuracy']:.3f} "
                    f"DTW-MT {summary['dtw_mt_per_instruction']:.2f} ({t2 - t0:.1f} s)"
                )
                if split.fold == 0 and name in keep_fold_models:
                    kept[name] = model
        except Exception as exc:  # noqa: BLE001 - reported per row when asked to keep going
            if not keep_going:
                raise ModelFailed(name, exc) from exc
            say(f"{name}: error {type(exc).__name__}: {exc}")
            out[name] = {"error": f"{type(exc).__name__}: {exc}"}
            continue
        out[name] = _aggregate(per_fold, manuals is not None)
        out[name]["seconds"] = time.perf_counter() - started

    result = {
        "ground_truth": truth.summary(),
        "folds": len(splits),
        "n_tasks": int(len(np.asarray(bundle.task_fold))),
        "n_demos": int(len(demo_task)),
        "n_tasks_scored": int(sum(len(s.test_tasks) for s in splits)),
        "n_tasks_without_demonstrations": truth.summary()["tasks_without_demonstrations"],
        "seed": seed,
        "models": out,
    }
    return Evaluation(result=result, splits=splits, fold_models=kept)


def _aggregate(per_fold: list[dict[str, Any]], with_manuals: bool) -> dict[str, Any]:
    curves = np.array([[acc for _, acc in f["curve"]] for f in per_fold])
    thresholds = [t for t, _ in per_fold[0]["curve"]]
    return {
        "accuracy": metrics.mean_std([f["accuracy"] for f in per_fold]),
        "dtw_mt_per_instruction": metrics.mean_std([f["dtw_mt_per_instruction"] for f in per_fold]),
        "dtw_mt_per_manual": (
            metrics.mean_std([f["dtw_mt_per_manual"] for f in per_fold]) if with_manuals else None
        ),
        "curve": [[t, float(a)] for t, a in zip(thresholds, curves.mean(axis=0), strict=True)],
        "per_fold": [
            {
                k: f[k]
                for k in (
                    "fold",
                    "n",
                    "accuracy",
                    "dtw_mt_per_instruction",
                    "dtw_mt_per_manual",
                    "fit_s",
                    "predict_s",
                )
            }
            for f in per_fold
        ],
    }
