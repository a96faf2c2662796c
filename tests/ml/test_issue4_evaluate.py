"""Issue 4, item 7: the evaluation's numbers against a case computed by hand, and its JSON schema.

The trajectories are two identical waypoints at the part-frame origin that differ only in a
rotation about z (and, for one demo, the gripper state). There w = exp(-gamma * 0) = 1 and
d_T = 0, so DTW-MT = (angle difference in degrees / alpha_R) * (1 + beta [gripper differs]) with
alpha_R = 3.75 and beta = 1 (ml/dtw.py; paper, "Loss Function for Manipulation Trajectory"):
every value below is plain arithmetic.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pytest

from ml import evaluate, metrics
from ml.bundle import Bundle

ALPHA_R_DEG = 3.75


def _still(angle_deg: float, gripper: int = 0) -> np.ndarray:
    """Two identical waypoints at the origin, gripper ``gripper``, turned ``angle_deg`` about z."""
    half = np.radians(angle_deg) / 2.0
    row = [gripper, 0.0, 0.0, 0.0, 0.0, 0.0, np.sin(half), np.cos(half)]
    return np.array([row, row])


# task -> (fold, manual); task 4 has no demonstration at all
TASKS = [(0, "A"), (0, "A"), (1, "B"), (1, "C"), (1, "D"), (1, "C")]
# demo -> (task, source, angle, gripper); source 0 crowd, 1 expert
DEMOS = [
    (0, 0, 15.0, 0),  # 0: crowd of task 0
    (0, 1, 0.0, 0),  # 1: expert of task 0
    (1, 0, 75.0, 1),  # 2: crowd of task 1, gripper closed
    (1, 1, 30.0, 0),  # 3: expert of task 1
    (2, 0, 41.25, 0),  # 4: crowd of task 2
    (2, 1, 0.0, 0),  # 5: expert of task 2
    (3, 0, 0.0, 0),  # 6: crowd of task 3
    (3, 1, 60.0, 0),  # 7: expert of task 3
    (5, 0, 50.0, 0),  # 8: crowd of task 5
    (5, 1, 22.5, 0),  # 9: expert of task 5
]
# what the fixed model transfers to each test task (a crowd demo of the other fold)
TRANSFER = {0: 4, 1: 6, 2: 0, 3: 2, 5: 0}
# by hand: DTW-MT of the transfer against the test task's expert
#   task 0: demo 4 (41.25) vs expert 0     -> 41.25 / 3.75       = 11
#   task 1: demo 6 (0)     vs expert 30    -> 30 / 3.75          = 8
#   task 2: demo 0 (15)    vs expert 0     -> 15 / 3.75          = 4
#   task 3: demo 2 (75, g) vs expert 60    -> 15 / 3.75 * (1 + 1) = 8
#   task 5: demo 0 (15)    vs expert 22.5  -> 7.5 / 3.75         = 2
BY_HAND = {0: 11.0, 1: 8.0, 2: 4.0, 3: 8.0, 5: 2.0}


def hand_bundle(*, manuals: bool = True, experts: bool = True) -> Bundle:
    T = np.array([_still(a, g) for _, _, a, g in DEMOS])
    return Bundle(
        P=np.eye(len(TASKS), 3, dtype=np.float32) + 0.25,
        L=np.eye(len(TASKS), 2, dtype=np.float32) + 0.5,
        T=T,
        demo_task=np.array([t for t, _, _, _ in DEMOS]),
        task_fold=np.array([f for f, _ in TASKS]),
        task_manual=np.array([m for _, m in TASKS]) if manuals else None,
        demo_source=np.array([s for _, s, _, _ in DEMOS]) if experts else None,
        T_dense=T.reshape(-1, 8),
        T_dense_offsets=np.arange(0, 2 * len(DEMOS) + 1, 2),
    )


class Fixed:
    """Transfers the demo of TRANSFER to every test task (a stand-in for a fitted model)."""

    name = "fixed"
    requires: frozenset[str] = frozenset()

    def fit(self, bundle: Any, train_tasks: np.ndarray, *, seed: int) -> None:
        self.train = set(np.asarray(train_tasks).tolist())

    def predict(self, bundle: Any, test_tasks: np.ndarray) -> np.ndarray:
        return np.array([TRANSFER[int(t)] for t in test_tasks], dtype=np.int64)


def _run(bundle: Bundle) -> dict[str, Any]:
    result = evaluate.cross_validate(bundle, {"fixed": Fixed}, folds=2, log=lambda m: None)
    return json.loads(json.dumps(result.to_json()))  # what --json writes, read back


def test_dtw_mt_of_the_hand_case() -> None:
    b = hand_bundle()
    dense = b.dense_list()
    for task, demo in TRANSFER.items():
        expert = [j for j, (t, s, _, _) in enumerate(DEMOS) if t == task and s == 1][0]
        got = metrics.score([demo], [expert], dense)[0]
        assert got == pytest.approx(BY_HAND[task], abs=1e-9)


def test_table_1_numbers_match_the_hand_computation() -> None:
    res = _run(hand_bundle())
    row = res["models"]["fixed"]
    # fold 0 tests tasks 0, 1: values 11, 8 -> accuracy 1/2, mean 9.5, manual A only -> 9.5
    # fold 1 tests tasks 2, 3, 5: values 4, 8, 2 -> accuracy 1, mean 14/3,
    #   manuals B = 4 and C = (8 + 2) / 2 = 5 -> 4.5
    # mean and population std over the two folds
    inst = (9.5 + 14.0 / 3.0) / 2.0, (9.5 - 14.0 / 3.0) / 2.0
    assert row["accuracy"] == pytest.approx({"mean": 0.75, "std": 0.25})
    assert row["dtw_mt_per_instruction"] == pytest.approx({"mean": inst[0], "std": inst[1]})
    assert row["dtw_mt_per_manual"] == pytest.approx({"mean": 7.0, "std": 2.5})
    curve = dict((t, a) for t, a in row["curve"])
    assert [t for t, _ in row["curve"]] == pytest.approx(list(np.arange(0.0, 30.5, 0.5)))
    # mean over folds of the share below the threshold
    expected = {0.0: 0.0, 2.0: 0.0, 2.5: 1 / 6, 4.5: 1 / 3, 8.5: 0.75, 10.5: 0.75, 11.5: 1.0}
    for t, acc in expected.items():
        assert curve[t] == pytest.approx(acc), t
    assert curve[30.0] == 1.0
    assert [f["n"] for f in row["per_fold"]] == [2, 3]
    assert [f["accuracy"] for f in row["per_fold"]] == pytest.approx([0.5, 1.0])


def test_per_manual_is_not_the_per_instruction_mean() -> None:
    # one fold with three instructions of two manuals: (4 + 8) / 2 = 6 per manual, but
    # (4 + 8 + 8) / 3 = 6.67 per instruction: the two columns of Table 1 differ
    values, manuals = np.array([4.0, 8.0, 8.0]), ["B", "C", "C"]
    assert metrics.per_manual(values, manuals) == pytest.approx(6.0)
    assert metrics.per_instruction(values) == pytest.approx(20.0 / 3.0)


def test_json_schema_is_the_issue_s() -> None:
    res = _run(hand_bundle())
    assert {"ground_truth", "folds", "n_tasks", "n_demos", "models"} <= set(res)
    assert res["folds"] == 2 and res["n_tasks"] == 6 and res["n_demos"] == 10
    row = res["models"]["fixed"]
    assert {"accuracy", "dtw_mt_per_instruction", "dtw_mt_per_manual", "curve"} <= set(row)
    for key in ("accuracy", "dtw_mt_per_instruction", "dtw_mt_per_manual"):
        assert set(row[key]) == {"mean", "std"}
        assert all(isinstance(v, float) for v in row[key].values())
    assert 0.0 <= row["accuracy"]["mean"] <= 1.0  # a fraction, not a percentage
    assert all(len(point) == 2 for point in row["curve"])
    assert row["curve"][0][0] == 0.0 and row["curve"][-1][0] == 30.0


def test_tasks_without_demonstrations_are_counted_not_scored() -> None:
    res = _run(hand_bundle())
    assert res["n_tasks_without_demonstrations"] == 1
    assert res["n_tasks_scored"] == 5
    assert res["ground_truth"]["tasks_without_demonstrations"] == 1


def test_per_manual_is_null_without_manuals() -> None:
    res = _run(hand_bundle(manuals=False))
    row = res["models"]["fixed"]
    assert row["dtw_mt_per_manual"] is None
    assert row["accuracy"] == pytest.approx({"mean": 0.75, "std": 0.25})


def test_ground_truth_says_expert_or_consensus() -> None:
    res = _run(hand_bundle())
    assert res["ground_truth"]["kind"] == "expert"
    assert res["ground_truth"]["expert_tasks"] == 5
    # without demo_source every demo is crowd: the ground truth is the consensus tau*; with
    # two demos per task that is the first (both have the same mean distance)
    b = hand_bundle(experts=False)
    truth = metrics.ground_truth(b)
    assert truth.demo.tolist() == [0, 2, 4, 6, -1, 8]
    assert truth.kind.tolist() == ["crowd_consensus"] * 4 + ["none", "crowd_consensus"]
    assert _run(b)["ground_truth"]["kind"] == "crowd consensus tau*"
    # experts for some tasks only: said so, with the counts of each
    mixed = hand_bundle()
    mixed.demo_source = np.array([0, 1, 0, 1, 0, 0, 0, 0, 0, 1])
    summary = metrics.ground_truth(mixed).summary()
    assert summary["kind"] == "expert where present, else crowd consensus tau*"
    assert (summary["expert_tasks"], summary["consensus_tasks"]) == (3, 2)
