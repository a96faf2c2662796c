"""Editor seeds (app/services/seeds.py): another object of the same fold, a similar
instruction, never the object itself; identity transfer in part coordinates; stable per slot."""

from __future__ import annotations

import random
from typing import Any

import numpy as np
from sqlalchemy import select

from app.models import Demonstration, Instruction, Manual, Object
from app.services.seeds import Candidate, default_seed, pick_transfer, seed_for, similarities
from ml.trajectory import to_part, to_world
from tests.app.crowd_data import (
    auth,
    crowd_client,
    load,
    prolific,
    tasks_dataset,
    to_assignments,
)


def _cand(demo: int, ins: int, text: str, obj: int, fold: int) -> Candidate:
    return Candidate(demo, ins, text, obj, f"o{obj}", fold, [[0, 0, 0, 0, 0, 0, 0, 1]] * 2)


def test_similarity_is_bag_of_words_cosine() -> None:
    s = similarities(
        "Turn the knob clockwise", ["rotate the knob clockwise", "pull the lever", "the a an"]
    )
    assert s[0] > s[1] == 0.0 and s[2] == 0.0
    assert np.isclose(s[0], 2 / 3)  # {turn, knob, clockwise} vs {rotate, knob, clockwise}


def test_pick_transfer_same_fold_other_object_similar_text() -> None:
    pool = [
        _cand(1, 10, "turn the knob", obj=1, fold=0),  # the object itself: never
        _cand(2, 20, "turn the knob", obj=2, fold=1),  # other fold: never
        _cand(3, 30, "turn the knob", obj=3, fold=0),  # the best match
        _cand(4, 40, "pull the lever", obj=4, fold=0),
        _cand(5, 50, "push the lever", obj=5, fold=0),
        _cand(6, 60, "press the red button", obj=6, fold=0),
    ]
    picks = set()
    for k in range(200):
        c = pick_transfer(
            "turn the knob", object_id=1, fold=0, candidates=pool, rng=random.Random(k)
        )
        assert c is not None
        picks.add(c.demonstration_id)
    assert 1 not in picks and 2 not in picks
    assert 3 in picks  # TOP_K = 3 instructions: 30 plus two others tied at zero
    assert (
        pick_transfer("x", object_id=1, fold=0, candidates=pool[:2], rng=random.Random(0)) is None
    )


def test_transfer_is_the_identity_in_part_coordinates() -> None:
    # a demonstration in its own part frame, shown on another part: the world poses follow the
    # target part, the part-frame numbers are unchanged
    rows = np.array(
        [[0, 0.1, 0.0, 0.05, 0, 0, 0, 1], [1, 0.0, 0.02, 0.0, 0, 0, 0.3826834, 0.9238795]]
    )
    src = ((0.5, 0.1, 0.8), (0.0, 0.0, 0.7071068, 0.7071068))
    dst = ((-0.2, 0.4, 1.1), (0.3826834, 0.0, 0.0, 0.9238795))
    world_src = to_world(rows, *src)
    world_dst = to_world(rows, *dst)
    assert not np.allclose(world_src[:, 1:4], world_dst[:, 1:4])
    assert np.allclose(to_part(world_dst, *dst), to_part(world_src, *src), atol=1e-7)


def test_seed_for_on_the_database(db: Any) -> None:
    # fold 0: obj0, obj1, obj3; fold 1: obj2. Every instruction has two demos.
    demos = {
        (i, j): [("expert", "accepted"), ("crowd", "pending")] for i in range(4) for j in (1, 2)
    }
    demos[(3, 1)] = [("crowd", "rejected")]  # a bad demo never seeds
    load(db, tasks_dataset([0, 0, 1, 0], demos=demos))
    with db.session() as s:
        obj_of = {
            d.id: s.get(Manual, s.get(Instruction, d.instruction_id).manual_id).object_id  # type: ignore[union-attr]
            for d in s.scalars(select(Demonstration))
        }
        fold_of = dict(s.execute(select(Object.id, Object.fold)).all())
        status = dict(s.execute(select(Demonstration.id, Demonstration.status)).all())
        for ins in s.scalars(select(Instruction)):
            own = ins.manual.object
            if own.fold != 0:
                continue
            seen = set()
            for k in range(25):
                seed = seed_for(s, instruction=ins, key=f"t{k}")
                assert seed.kind == "transfer" and seed.demonstration_id is not None
                src = obj_of[seed.demonstration_id]
                assert src != own.id and fold_of[src] == own.fold
                assert status[seed.demonstration_id] != "rejected"
                seen.add(seed.demonstration_id)
            assert len(seen) > 1  # random among the candidates
            again = seed_for(s, instruction=ins, key="t0")
            assert again == seed_for(s, instruction=ins, key="t0")  # deterministic per key
        # obj2 is alone in fold 1: the default seed, never another fold's demonstration
        lonely = s.scalars(select(Instruction).join(Manual).where(Manual.object_id == 3)).first()
        assert lonely is not None
        seed = seed_for(s, instruction=lonely, key="x")
        assert seed.kind == "default" and seed.waypoints == default_seed()


def test_seed_route_is_remembered_per_slot(db: Any) -> None:
    demos = {
        (i, j): [("crowd", "accepted"), ("crowd", "pending"), ("expert", "accepted")]
        for i in range(3)
        for j in (1, 2)
    }
    load(db, tasks_dataset([0, 0, 0], demos=demos))
    with crowd_client(db, crowd_session_size=1, crowd_target_per_task=9) as c:
        token = prolific(c, "w1")
        doc = to_assignments(c, token)
        a = doc["assignments"][0]
        task = c.get(f"/api/v1/crowd/assignments/{a['id']}", headers=auth(token)).json()
        ins = task["instructions"][0]["id"]
        url = f"/api/v1/crowd/assignments/{a['id']}/seed?instruction_id={ins}"
        first = c.get(url, headers=auth(token)).json()
        assert first["source"]["kind"] == "transfer"
        assert first["source"]["object_name"] != task["object"]["name"]
        assert c.get(url, headers=auth(token)).json() == first
        assert (
            c.get(
                f"/api/v1/crowd/assignments/{a['id']}/seed?instruction_id=9999", headers=auth(token)
            ).status_code
            == 404
        )
