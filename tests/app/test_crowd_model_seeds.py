"""Seeds from a serving model (app/services/model_seeds.py): a real checkpoint trained for a
few epochs on a generated dataset; its suggestion comes from another object of the same fold,
and an unusable checkpoint falls back to transferred seeds."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from app.models import Demonstration, Instruction, Manual
from tests.app.crowd_data import auth, crowd_client, load, prolific, to_assignments


@pytest.fixture(scope="module")
def trained(tmp_path_factory: pytest.TempPathFactory) -> tuple[Any, Path]:
    from ml.bundle import bundle_from_dataset
    from ml.checkpoint import save_checkpoint
    from ml.synthetic import generate
    from ml.train import EmbeddingModel, TrainConfig

    ds = generate(4, seed=2, folds=1, scene_points=2000, points_per_part=300)
    bundle = bundle_from_dataset(ds)
    cfg = TrainConfig(
        quiet=True,
        sda_epochs=1,
        pretrain_epochs=1,
        finetune_epochs=2,
        eval_every=1,
        patience=5,
        batch_size=16,
        val_fraction=0.2,
        min_val_tasks=2,
        thresholds=((5.0, 10.0),),
    )
    model = EmbeddingModel(cfg)
    model.fit(bundle, np.arange(bundle.n_tasks), seed=0)
    path = save_checkpoint(model, bundle, tmp_path_factory.mktemp("ck") / "checkpoint")
    return ds, path


def test_model_seed_from_another_object(db: Any, trained: tuple[Any, Path]) -> None:
    ds, path = trained
    load(db, ds)
    with crowd_client(
        db, crowd_session_size=1, seed_checkpoint=path, crowd_target_per_task=100
    ) as c:
        token = prolific(c, "w1")
        aid = to_assignments(c, token)["assignments"][0]["id"]
        task = c.get(f"/api/v1/crowd/assignments/{aid}", headers=auth(token)).json()
        for ins in task["instructions"]:
            doc = c.get(
                f"/api/v1/crowd/assignments/{aid}/seed?instruction_id={ins['id']}",
                headers=auth(token),
            ).json()
            assert doc["source"]["kind"] == "model"
            assert doc["source"]["object_name"] != task["object"]["name"]
            assert len(doc["waypoints"]) >= 2
            with db.session() as s:
                demo = s.get(Demonstration, doc["source"]["demonstration_id"])
                assert demo is not None
                src = s.get(Manual, s.get(Instruction, demo.instruction_id).manual_id)  # type: ignore[union-attr]
                assert src is not None and src.object_id != task["object"]["id"]
                # the library trajectory, unchanged in part coordinates
                assert np.allclose(
                    [w["t"] for w in doc["waypoints"]],
                    np.array(demo.waypoints)[:, 1:4],
                    atol=1e-6,
                ) or len(doc["waypoints"]) != len(demo.waypoints)


def test_unusable_checkpoint_falls_back_to_transfer(
    db: Any, tmp_path: Path, trained: tuple[Any, Path]
) -> None:
    ds, _ = trained
    load(db, ds)
    (tmp_path / "broken").mkdir()
    with crowd_client(
        db, crowd_session_size=1, seed_checkpoint=tmp_path / "broken", crowd_target_per_task=100
    ) as c:
        token = prolific(c, "w1")
        aid = to_assignments(c, token)["assignments"][0]["id"]
        task = c.get(f"/api/v1/crowd/assignments/{aid}", headers=auth(token)).json()
        ins = task["instructions"][0]["id"]
        doc = c.get(
            f"/api/v1/crowd/assignments/{aid}/seed?instruction_id={ins}", headers=auth(token)
        ).json()
        assert doc["source"]["kind"] == "transfer"
