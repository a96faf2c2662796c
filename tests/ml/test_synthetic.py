"""The synthetic generator (ml/synthetic): determinism, coverage, counts, folds, noise, and that
the expert trajectories do what the instructions say. Tiny point counts keep it quick."""

from __future__ import annotations

from collections import Counter, defaultdict
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from ml import trajectory
from ml.dataset import Dataset, read_dataset, write_dataset
from ml.frames import part_frame
from ml.synthetic import generate, paper_sized
from ml.synthetic.crowd import NOISE_KINDS
from ml.synthetic.shapes import FAMILIES

SMALL = {"scene_points": 400, "points_per_part": 150}


@pytest.fixture(scope="module")
def ds() -> Dataset:
    return generate(14, seed=5, **SMALL)


@pytest.fixture(scope="module")
def medium() -> Dataset:
    """Forty objects with very few points: enough of every motion class."""
    return generate(40, seed=0, scene_points=300, points_per_part=60, meshes=False)


def _files(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in root.rglob("*") if p.is_file()}


def test_same_seed_same_bytes_other_seed_differs(tmp_path: Path) -> None:
    write_dataset(generate(5, seed=3, **SMALL), tmp_path / "a")
    write_dataset(generate(5, seed=3, **SMALL), tmp_path / "b")
    write_dataset(generate(5, seed=4, **SMALL), tmp_path / "c")
    assert _files(tmp_path / "a") == _files(tmp_path / "b")
    assert (
        _files(tmp_path / "a")["demonstrations.jsonl"]
        != _files(tmp_path / "c")["demonstrations.jsonl"]
    )


def test_objects_do_not_depend_on_how_many_follow() -> None:
    few, more = generate(3, seed=8, **SMALL), generate(6, seed=8, **SMALL)
    for a, b in zip(few.parts, more.parts[: len(few.parts)], strict=True):
        assert (a.id, a.name, a.label, a.origin) == (b.id, b.name, b.label, b.origin)


def test_written_dataset_round_trips(tmp_path: Path, ds: Dataset) -> None:
    write_dataset(ds, tmp_path / "a")
    write_dataset(read_dataset(tmp_path / "a"), tmp_path / "b")
    assert _files(tmp_path / "a") == _files(tmp_path / "b")


def test_every_family_appears_in_ten_objects() -> None:
    small = generate(10, seed=11, **SMALL)
    assert {p.label for p in small.parts} == set(FAMILIES)
    assert len(FAMILIES) >= 8


def test_paper_sized_counts() -> None:
    big = paper_sized(seed=1, scene_points=300, points_per_part=40, meshes=False)
    crowd = [d for d in big.demonstrations if d.source == "crowd"]
    experts = [d for d in big.demonstrations if d.source == "expert"]
    assert (len(big.objects), len(big.parts), len(big.instructions)) == (116, 249, 250)
    assert len(crowd) == 1225 and len(experts) == 250
    assert sum(d.meta["noise"] is not None for d in crowd) == round(1225 / 3)
    assert len({d.worker for d in crowd}) <= 71
    assert 130 <= len({i.manual for i in big.instructions}) <= 190  # paper: 155 manuals


def test_exact_totals_and_bad_config() -> None:
    out = generate(6, seed=2, n_parts=10, n_instructions=12, n_crowd=40, **SMALL)
    assert (len(out.parts), len(out.instructions)) == (10, 12)
    assert sum(d.source == "crowd" for d in out.demonstrations) == 40
    with pytest.raises(ValueError, match="n_parts"):
        generate(2, seed=0, n_parts=40, **SMALL)
    with pytest.raises(ValueError, match="crowd_per_instruction"):
        generate(2, seed=0, crowd_per_instruction=(5, 2), **SMALL)
    with pytest.raises(ValueError, match="n_crowd"):
        generate(2, seed=0, n_crowd=10_000, **SMALL)


def test_folds_split_by_object_and_balanced(ds: Dataset) -> None:
    folds = Counter(o.fold for o in ds.objects)
    assert set(folds) == set(range(5))
    assert max(folds.values()) - min(folds.values()) <= 1
    three = generate(7, seed=1, folds=3, **SMALL)
    assert {o.fold for o in three.objects} == {0, 1, 2}


def test_crowd_counts_noise_fraction_and_kinds(ds: Dataset) -> None:
    per = Counter(d.instruction for d in ds.demonstrations if d.source == "crowd")
    assert set(per) == {i.id for i in ds.instructions}
    assert all(3 <= n <= 8 for n in per.values())
    crowd = [d for d in ds.demonstrations if d.source == "crowd"]
    noisy = [d for d in crowd if d.meta["noise"] is not None]
    assert len(noisy) == round(len(crowd) / 3)
    assert {d.meta["noise"] for d in noisy} <= set(NOISE_KINDS)
    assert all(d.worker and d.worker.startswith("w") for d in crowd)
    clean = generate(4, seed=5, noise_fraction=0.0, crowd_per_instruction=(2, 2), **SMALL)
    crowd = [d for d in clean.demonstrations if d.source == "crowd"]
    assert len(crowd) == 2 * len(clean.instructions)
    assert all(d.meta["noise"] is None for d in crowd)
    scaled = generate(3, seed=5, crowd_per_instruction=(40, 40), **SMALL)
    assert sum(d.source == "crowd" for d in scaled.demonstrations) == 40 * len(scaled.instructions)


def test_good_demonstrations_differ_in_timing(ds: Dataset) -> None:
    lengths = {len(d.waypoints) for d in ds.demonstrations if d.meta["noise"] is None}
    assert len(lengths) >= 4


def test_part_frames_are_what_the_system_computes(ds: Dataset) -> None:
    for p in ds.parts:
        frame = part_frame(ds.clouds[p.cloud].points)
        np.testing.assert_allclose(p.origin, frame.origin, atol=1e-9)
        assert abs(abs(float(np.dot(p.q, frame.q))) - 1.0) < 1e-9


def test_scene_cloud_holds_the_parts(ds: Dataset) -> None:
    for o in ds.objects:
        scene = ds.clouds[o.cloud]
        assert len(scene.points) == SMALL["scene_points"]
        rows = {tuple(r) for r in scene.points.tolist()}
        for p in (p for p in ds.parts if p.object == o.id):
            pts = ds.clouds[p.cloud].points
            assert sum(tuple(r) in rows for r in pts.tolist()) >= 1
            assert ds.clouds[p.cloud].colors.dtype == np.uint8


def test_articulations_and_meshes(ds: Dataset) -> None:
    for p in ds.parts:
        art = p.articulation
        assert art is not None
        if p.label == "nozzle":
            assert art.type == "fixed" and p.mesh is None
        else:
            assert art.type in ("revolute", "prismatic")
            assert abs(np.linalg.norm(art.axis) - 1.0) < 1e-9
            assert art.limits[0] <= 0.0 <= art.limits[1]
            assert p.mesh is not None and ds.meshes[p.mesh][:4] == b"glTF"


def _world(d, part):  # type: ignore[no-untyped-def]
    return trajectory.to_world(d.waypoints, part.origin, part.q)


def test_expert_closes_on_the_part_and_releases(ds: Dataset) -> None:
    parts = {p.id: p for p in ds.parts}
    inst = {i.id: i for i in ds.instructions}
    experts = [d for d in ds.demonstrations if d.source == "expert"]
    assert Counter(d.instruction for d in experts) == Counter(list(inst))
    for d in experts:
        part = parts[inst[d.instruction].part]
        world = _world(d, part)
        trajectory.validate(d.waypoints)
        g = d.waypoints[:, 0]
        tree = cKDTree(ds.clouds[part.cloud].points)
        if part.label == "nozzle":  # holding a cup below the spout
            assert set(g) == {2.0}
            pts = ds.clouds[part.cloud].points
            stay = world[2]
            above = pts[np.linalg.norm(pts[:, :2] - stay[1:3], axis=1) < 0.04]
            assert len(above) and stay[3] < above[:, 2].min()  # the cup is under the spout
            assert tree.query(stay[1:4])[0] < 0.25
            continue
        assert g[0] == 0 and g[-1] == 0 and 1.0 in g
        nearest = min(tree.query(row[1:4])[0] for row in world[g == 1])
        assert nearest < 0.03, d.id  # the closed hand is on the (scanned) part


def test_same_words_need_different_motions_for_horizontal_and_vertical_knobs(
    medium: Dataset,
) -> None:
    """'Turn the knob clockwise': front knobs twist about a horizontal axis, top knobs about
    the vertical, so the expert's rotation while closed differs (paper: shape matters)."""
    big = medium
    parts = {p.id: p for p in big.parts}
    inst = {i.id: i for i in big.instructions}
    axes: dict[str, list[float]] = defaultdict(list)
    for d in big.demonstrations:
        task = d.meta["task"]
        if d.source != "expert" or not task.startswith("knob/"):
            continue
        world = _world(d, parts[inst[d.instruction].part])
        closed = world[world[:, 0] == 1]
        turn = Rotation.from_quat(closed[-1, 4:8]) * Rotation.from_quat(closed[0, 4:8]).inv()
        axis = turn.as_rotvec()
        axes[task.split("/")[1]].append(abs(axis[2]) / np.linalg.norm(axis))
    assert axes["front"] and axes["top"]
    assert max(axes["front"]) < 0.2 and min(axes["top"]) > 0.95
    texts = [i.text.lower() for i in big.instructions if parts[i.part].label == "knob"]
    assert any("turn" in t for t in texts) and any("rotate" in t or "twist" in t for t in texts)


def _nearest_approach(expert: np.ndarray, demo: np.ndarray) -> float:
    """How close the demo's hand (closed or holding) comes to where the expert's hand acts."""
    acting = expert[expert[:, 0] > 0]
    key = acting[np.argmin(np.linalg.norm(acting[:, 1:4], axis=1)), 1:4]
    hand = demo[demo[:, 0] > 0]
    return float(np.linalg.norm(hand[:, 1:4] - key, axis=1).min())


def test_noisy_kinds_are_noisy(ds: Dataset) -> None:
    experts = {d.instruction: d for d in ds.demonstrations if d.source == "expert"}
    expert_rows = {d.waypoints.tobytes() for d in experts.values()}
    seen = set()
    for d in ds.demonstrations:
        kind = d.meta.get("noise")
        seen.add(kind)
        ex = experts[d.instruction].waypoints
        if kind == "gripper_never_closed":
            assert set(d.waypoints[:, 0]) == {0.0}
        elif kind == "seed_unedited":
            assert d.waypoints.tobytes() in expert_rows
            assert d.meta["seed_from"] != d.instruction
        elif kind == "offset_grasp":
            assert _nearest_approach(ex, d.waypoints) > 0.04
        elif kind is None and d.source == "crowd":
            assert _nearest_approach(ex, d.waypoints) < 0.03
    assert {"gripper_never_closed", "seed_unedited", "offset_grasp", None} <= seen


def test_language_uses_synonyms(medium: Dataset) -> None:
    words = " ".join(i.text.lower() for i in medium.instructions)
    for group in (("nozzle", "spout", "tap", "faucet"), ("turn", "rotate", "twist")):
        assert sum(w in words for w in group) >= 2, group
