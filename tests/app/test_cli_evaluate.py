"""``robobarista evaluate`` end to end on a small synthetic bundle (real files, real models)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from app.cli import cli
from ml.bundle import bundle_from_dataset, save_bundle
from ml.synthetic import generate


@pytest.fixture(scope="module")
def bundle_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    ds = generate(8, seed=1, folds=2, points_per_part=200, scene_points=500)
    path = tmp_path_factory.mktemp("eval") / "features.npz"
    save_bundle(bundle_from_dataset(ds), path)
    return path


def test_evaluate_writes_json_and_report(bundle_file: Path, tmp_path: Path) -> None:
    out, rep = tmp_path / "eval.json", tmp_path / "report"
    result = CliRunner().invoke(
        cli,
        [
            "evaluate",
            "--features",
            str(bundle_file),
            "--folds",
            "2",
            "--models",
            "chance,part_classifier",
            "--json",
            str(out),
            "--report",
            str(rep),
        ],
    )
    assert result.exit_code == 0, result.output
    data = json.loads(out.read_text())
    assert data["folds"] == 2 and set(data["models"]) == {"chance", "part_classifier"}
    assert 0.0 <= data["models"]["chance"]["accuracy"]["mean"] <= 1.0
    assert (rep / "table1.md").read_text().count("| chance |") == 1
    assert (rep / "accuracy_threshold.png").stat().st_size > 0


def test_unknown_model_exits_2(bundle_file: Path) -> None:
    result = CliRunner().invoke(
        cli, ["evaluate", "--features", str(bundle_file), "--models", "chance,nope"]
    )
    assert result.exit_code == 2 and "unknown model(s) nope" in result.output


def test_missing_bundle_exits_2_naming_the_file(tmp_path: Path) -> None:
    missing = tmp_path / "none.npz"
    result = CliRunner().invoke(cli, ["evaluate", "--features", str(missing)])
    assert result.exit_code == 2 and str(missing) in result.output


def test_too_many_folds_exits_2(bundle_file: Path) -> None:
    result = CliRunner().invoke(
        cli, ["evaluate", "--features", str(bundle_file), "--folds", "5", "--models", "chance"]
    )
    assert result.exit_code == 2 and "distinct" in result.output


def test_threads_option_applies_to_the_fits_and_is_restored(
    bundle_file: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``--threads`` sets torch's thread count while the models fit, then puts it back."""
    import torch

    from ml.baselines import chance

    seen: list[int] = []
    fit = chance.ChanceModel.fit

    def spy(self, *args, **kwargs):  # type: ignore[no-untyped-def]
        seen.append(torch.get_num_threads())
        return fit(self, *args, **kwargs)

    monkeypatch.setattr(chance.ChanceModel, "fit", spy)
    before = torch.get_num_threads()
    args = ["evaluate", "--features", str(bundle_file), "--folds", "2", "--models", "chance"]
    result = CliRunner().invoke(cli, [*args, "--threads", "1"])
    assert result.exit_code == 0, result.output
    assert seen == [1, 1] and torch.get_num_threads() == before
    refused = CliRunner().invoke(cli, [*args, "--threads", "0"])
    assert refused.exit_code == 2
