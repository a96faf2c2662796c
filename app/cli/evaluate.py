"""``robobarista evaluate``: cross-validated Table 1 of every model (ml/evaluate.py).

    robobarista evaluate --features F.npz --folds 5 --models all --json OUT.json --report DIR
    robobarista evaluate --dataset DIR --models chance,tasksim_weights,ours

Bad input (an unreadable bundle or dataset, an unknown model, a fold with nothing to score)
exits with status 2 and one line on stderr naming the file (and line, for dataset files),
before any model is fitted. A model that fails on good input exits with status 1 naming the
model (``--keep-going`` reports it as an ``error`` row and runs the others).
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, NoReturn

import typer

from app.cli import cli
from app.cli.ml import load_bundle_source

if TYPE_CHECKING:
    from ml.bundle import Bundle

EXIT_BAD_INPUT = 2
EXIT_MODEL_FAILED = 1


def _fail(message: str) -> NoReturn:
    typer.echo(message, err=True)
    raise typer.Exit(EXIT_BAD_INPUT)


def _load(features: Path | None, dataset: Path | None) -> Bundle:
    if (features is None) == (dataset is None):
        _fail("evaluate: give exactly one of --features F.npz or --dataset DIR")
    return load_bundle_source(features, dataset)


def _embedding_rows(factories: Mapping[str, Callable[[], object]]) -> tuple[str, ...]:
    """Selected rows whose models embed into h3 and h2,pl (the t-SNE figures, paper Figs.
    11-12): ``ours`` first when selected, then the others in Table 1 order."""
    rows = [
        name
        for name, make in factories.items()
        if all(hasattr(make(), attr) for attr in ("embed_tasks", "embed_demos"))
    ]
    return tuple(sorted(rows, key=lambda name: name != "ours"))


@cli.command("evaluate")
def evaluate_command(
    features: Annotated[
        Path | None, typer.Option("--features", help="Feature bundle (.npz) to evaluate on.")
    ] = None,
    dataset: Annotated[
        Path | None, typer.Option("--dataset", help="Dataset directory (native or original).")
    ] = None,
    folds: Annotated[int, typer.Option("--folds", min=2, help="Cross-validation folds.")] = 5,
    models: Annotated[
        str, typer.Option("--models", help="'all' or comma-separated model names.")
    ] = "all",
    json_out: Annotated[
        Path | None, typer.Option("--json", help="Write the evaluation JSON here.")
    ] = None,
    report: Annotated[
        Path | None, typer.Option("--report", help="Write the report directory here.")
    ] = None,
    seed: Annotated[int, typer.Option("--seed", help="Base seed of every fit.")] = 0,
    keep_going: Annotated[
        bool, typer.Option("--keep-going", help="Report a failing model and run the rest.")
    ] = False,
    threads: Annotated[
        int,
        typer.Option(
            "--threads",
            min=1,
            help="CPU threads (torch and BLAS) of every fit; 1 makes a run repeatable.",
        ),
    ] = 1,
) -> None:
    """Cross-validate Table 1's models by object fold; print the JSON (paper, "Results").

    The fits run on ``--threads`` threads (default 1), every runtime included
    (``ml.evaluate.fit_threads``): some baselines give other results on other thread counts."""
    from ml import evaluate
    from ml import report as report_mod
    from ml.baselines import select

    try:
        factories = select(models)
    except ValueError as exc:
        _fail(f"--models: {exc}")
    bundle = _load(features, dataset)
    keep = _embedding_rows(factories) if report is not None else ()
    try:
        with evaluate.fit_threads(bundle, threads):
            ev = evaluate.cross_validate(
                bundle,
                factories,
                folds=folds,
                seed=seed,
                keep_fold_models=keep,
                keep_going=keep_going,
            )
    except evaluate.ModelFailed as exc:  # the input was fine: the model itself broke
        typer.echo(f"evaluate: {exc} (--keep-going reports it and runs the other rows)", err=True)
        raise typer.Exit(EXIT_MODEL_FAILED) from None
    except ValueError as exc:
        _fail(f"{features or dataset}: {exc}")
    result = ev.to_json()
    text = json.dumps(result, indent=2)
    if json_out is not None:
        json_out.parent.mkdir(parents=True, exist_ok=True)
        json_out.write_text(text + "\n", encoding="utf-8")
    if report is not None:
        fitted = [ev.fold_models[n] for n in keep if n in ev.fold_models]
        files = report_mod.write_report(
            result,
            report,
            bundle=bundle,
            embedding_model=fitted[0] if fitted else None,
            train_tasks=ev.splits[0].train_tasks,
        )
        if not fitted:
            typer.echo("report: no t-SNE figures (no embedding model was fitted)", err=True)
        typer.echo(f"report: {', '.join(str(f) for f in files)}", err=True)
    sys.stdout.write(text + "\n")
