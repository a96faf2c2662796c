"""``robobarista features export`` and ``robobarista train`` (ml/bundle.py, ml/train.py).

    robobarista features export --out F.npz                   # from the database
    robobarista features export --out F.npz --dataset DIR     # from a dataset directory
    robobarista train --dataset DIR --out ckpt/ [--variant ours] [--seed 0]
    robobarista train --features F.npz --out ckpt/

Bad input (an unreadable bundle or dataset, an unknown variant, an empty vocabulary) exits
with status 2 and one line on stderr naming the file (and line, for dataset files); an
unreachable database exits with status 1.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, NoReturn

import typer

from app.cli import cli

if TYPE_CHECKING:
    from ml.bundle import Bundle

EXIT_BAD_INPUT = 2
EXIT_UNAVAILABLE = 1

features_cli = typer.Typer(
    help="Feature bundles (.npz) for training and evaluation (docs/feature-bundle.md).",
    no_args_is_help=True,
    rich_markup_mode="markdown",
)
cli.add_typer(features_cli, name="features")


def _fail(message: str, code: int = EXIT_BAD_INPUT) -> NoReturn:
    typer.echo(message, err=True)
    raise typer.Exit(code)


def _bundle_from_dataset_dir(dataset: Path) -> Bundle:
    from ml.bundle import bundle_from_dataset
    from ml.dataset import DatasetError, read_dataset

    try:
        ds = read_dataset(dataset)
    except DatasetError as exc:
        _fail(exc.located(dataset))
    except (OSError, ValueError) as exc:
        _fail(f"{dataset}: {exc}")
    try:
        return bundle_from_dataset(ds)
    except ValueError as exc:
        _fail(f"{dataset}: {exc}")


def _bundle_from_database() -> Bundle:
    from sqlalchemy.engine import make_url
    from sqlalchemy.exc import OperationalError

    from app.core.settings import get_settings
    from app.services.snapshot import snapshot_from_settings
    from ml.bundle import bundle_from_dataset

    try:
        settings = get_settings()
    except ValueError as exc:
        _fail(f"configuration error: {exc}")
    try:
        ds = snapshot_from_settings(settings)
    except OperationalError as exc:
        url = make_url(settings.database_url).render_as_string(hide_password=True)
        _fail(f"cannot reach the database {url}: {exc.orig}", EXIT_UNAVAILABLE)
    try:
        return bundle_from_dataset(ds)
    except ValueError as exc:
        _fail(f"database: {exc}")


def load_bundle_source(features: Path | None, dataset: Path | None) -> Bundle:
    """The bundle named by ``--features``, else built from ``--dataset``, else from the database;
    bad input exits 2 with one line naming the file (shared by train and evaluate)."""
    from ml.bundle import load_bundle

    if features is not None and dataset is not None:
        _fail("give at most one of --features F.npz and --dataset DIR")
    if features is not None:
        try:
            return load_bundle(features)
        except ValueError as exc:
            _fail(str(exc))
    if dataset is not None:
        return _bundle_from_dataset_dir(dataset)
    return _bundle_from_database()


@features_cli.command("export")
def features_export(
    out: Annotated[Path, typer.Option("--out", help="Bundle file to write (.npz).")],
    dataset: Annotated[
        Path | None,
        typer.Option("--dataset", help="Dataset directory (native or original); default: DB."),
    ] = None,
) -> None:
    """Compute the feature bundle (occupancy, bag of words, resampled trajectories)."""
    from ml.bundle import save_bundle

    start = time.perf_counter()
    bundle = load_bundle_source(None, dataset)
    save_bundle(bundle, out)
    typer.echo(
        f"wrote {out}: {bundle.n_tasks} tasks (Np={bundle.P.shape[1]}, Nl={bundle.L.shape[1]}), "
        f"{bundle.n_demos} demonstrations in {time.perf_counter() - start:.1f} s"
    )


@cli.command("train")
def train_command(
    out: Annotated[Path, typer.Option("--out", help="Checkpoint directory to write.")],
    features: Annotated[
        Path | None, typer.Option("--features", help="Feature bundle (.npz) to train on.")
    ] = None,
    dataset: Annotated[
        Path | None, typer.Option("--dataset", help="Dataset directory; default: the database.")
    ] = None,
    variant: Annotated[str, typer.Option("--variant", help="ours, ours_sda, lmnn, ...")] = "ours",
    seed: Annotated[int, typer.Option("--seed", help="Seed of every random choice.")] = 0,
    device: Annotated[str, typer.Option("--device", help="auto, cpu or cuda.")] = "auto",
    quiet: Annotated[bool, typer.Option("--quiet", help="No progress bar.")] = False,
    settings: Annotated[
        list[str] | None,
        typer.Option(
            "--set",
            help="TrainConfig override KEY=VALUE (JSON value), repeatable; "
            "e.g. --set finetune_epochs=40.",
        ),
    ] = None,
) -> None:
    """Train the deep multimodal embedding on every task and write a checkpoint directory."""
    from ml.train import VARIANTS, train_to_checkpoint

    if variant not in VARIANTS:
        _fail(f"--variant: unknown {variant!r}; known: {', '.join(VARIANTS)}")
    overrides: dict[str, object] = {}
    for item in settings or []:
        key, sep, value = item.partition("=")
        if not sep or not key:
            _fail(f"--set: expected KEY=VALUE, got {item!r}")
        try:
            overrides[key] = json.loads(value)
        except json.JSONDecodeError:
            overrides[key] = value
    start = time.perf_counter()
    bundle = load_bundle_source(features, dataset)
    try:
        model, path = train_to_checkpoint(
            bundle,
            out,
            variant_name=variant,
            seed=seed,
            quiet=quiet,
            device=device,
            overrides=overrides,
        )
    except (ValueError, TypeError) as exc:
        _fail(f"{features or dataset or 'database'}: {exc}")
    summary = {
        "checkpoint": str(path),
        "variant": variant,
        "thresholds": model.thresholds,
        "val_dtw_mt": model.val_score,
        **model.counts,
        "wall_s": round(time.perf_counter() - start, 2),
    }
    typer.echo(json.dumps(summary))
