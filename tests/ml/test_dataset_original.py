"""The original Robobarista layout (ml/dataset_original.py): a small directory written here."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from ml.dataset import DatasetError, read_dataset, write_dataset
from ml.frames import part_frame

LEVER_TRAJ = """\
open
[0.05, 0.0, 0.1, 0.0, 0.0, 0.0, 1.0]
[0.0, 0.0, 0.02, 0.0, 0.0, 0.0, 1.0]
close
[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]
[0.0, 0.0, -0.05, 0.0, 0.0, 0.3826834323650898, 0.9238795325112867]
open
"""

NOZZLE_TRAJ = """\
# a comment
open
[0.0, 0.1, -0.2, 0.0, 0.0, 0.0, 2.0]

hold cup
[0.0, 0.0, -0.15, 0.0, 0.0, 0.0, 1.0]
[0.0, 0.0, -0.15, 0.0, 0.0, 0.0, 1.0]
"""


def _csv(path: Path, centre: tuple[float, float, float], n: int, seed: int, header: bool) -> None:
    rng = np.random.default_rng(seed)
    pts = np.asarray(centre) + rng.normal(size=(n, 3)) * [0.05, 0.01, 0.01]
    rows = [
        f"{x:.6f},{y:.6f},{z:.6f},{r},{g},{b}"
        for (x, y, z), (r, g, b) in zip(pts, rng.integers(0, 256, size=(n, 3)), strict=True)
    ]
    path.write_text(("x,y,z,r,g,b\n" if header else "") + "\n".join(rows) + "\n")


def make_original(root: Path) -> Path:
    """obj001 (espresso machine: lever + nozzle, scene cloud file) and obj002 (urinal: list-form
    info, no scene cloud)."""
    root.mkdir()
    (root / "folds.json").write_text('{\n  "obj001": 0,\n  "obj002": 3\n}\n')
    o1 = root / "obj001"
    (o1 / "user_input").mkdir(parents=True)
    (o1 / "info.yaml").write_text(
        "name: espresso machine 1\n"
        "parts:\n"
        "  handle: {name: steam lever, label: lever}\n"
        "  spout: nozzle\n"
    )
    (o1 / "manual_make_tea.yaml").write_text(
        "title: Make hot water\n"
        "steps:\n"
        "  - [handle, Push down on the handle to add hot water]\n"
        "  - [spout, Hold the cup under the spout]\n"
    )
    _csv(o1 / "pointcloud_obj001_handle", (0.1, 0.0, 0.3), 60, 1, header=True)
    _csv(o1 / "pointcloud_obj001_spout.csv", (0.0, 0.05, 0.2), 40, 2, header=False)
    _csv(o1 / "pointcloud_obj001", (0.0, 0.0, 0.2), 300, 3, header=False)
    (o1 / "user_input" / "entries.yaml").write_text(
        "entries:\n"
        "  - {part: handle, uuid: a1b2, worker: w7, created: 2015-05-01 10:00:00}\n"
        "  - part: spout\n"
        "    uuid: c3d4\n"
        "    session: 17\n"
    )
    (o1 / "user_input" / "a1b2").write_text(LEVER_TRAJ)
    (o1 / "user_input" / "c3d4.txt").write_text(NOZZLE_TRAJ)
    o2 = root / "obj002"
    (o2 / "user_input").mkdir(parents=True)
    (o2 / "info.yaml").write_text("name: urinal 2\ncategory: urinal\nparts:\n  - id: flush\n")
    (o2 / "manual_flush.yaml").write_text("steps:\n  - [flush, Push down the handle]\n")
    _csv(o2 / "pointcloud_obj002_flush.txt", (0.3, 0.3, 0.9), 30, 4, header=False)
    (o2 / "user_input" / "x.yaml").write_text(
        "entries:\n  - {part: flush, uuid: e5, manual: flush, step: 1, status: flagged}\n"
    )
    (o2 / "user_input" / "e5").write_text(LEVER_TRAJ)
    return root


@pytest.fixture()
def original(tmp_path: Path) -> Path:
    return make_original(tmp_path / "orig")


def test_reads_original_layout(original: Path) -> None:
    ds = read_dataset(original)  # auto-detected by folds.json
    assert [(o.id, o.name, o.category, o.fold) for o in ds.objects] == [
        ("obj001", "espresso machine 1", "espresso_machine", 0),
        ("obj002", "urinal 2", "urinal", 3),
    ]
    assert [(p.id, p.name, p.label) for p in ds.parts] == [
        ("obj001/handle", "steam lever", "lever"),
        ("obj001/spout", "spout", "nozzle"),
        ("obj002/flush", "flush", None),
    ]
    assert [(i.id, i.manual, i.manual_title, i.step, i.part) for i in ds.instructions] == [
        ("obj001/make_tea/s1", "obj001/make_tea", "Make hot water", 1, "obj001/handle"),
        ("obj001/make_tea/s2", "obj001/make_tea", "Make hot water", 2, "obj001/spout"),
        ("obj002/flush/s1", "obj002/flush", "flush", 1, "obj002/flush"),
    ]
    d1, d2, d3 = ds.demonstrations
    assert (d1.id, d1.instruction, d1.worker, d1.source, d1.status) == (
        "a1b2",
        "obj001/make_tea/s1",
        "w7",
        "crowd",
        "accepted",
    )
    assert d1.created == "2015-05-01T10:00:00Z" and d2.created == "1970-01-01T00:00:00Z"
    assert d2.meta == {"session": 17} and d3.status == "flagged"
    # Gripper words set the state of what follows; the trailing "open" adds a waypoint in place.
    assert d1.waypoints[:, 0].tolist() == [0, 0, 1, 1, 0]
    np.testing.assert_array_equal(d1.waypoints[-1, 1:], d1.waypoints[-2, 1:])
    assert d2.waypoints[:, 0].tolist() == [0, 2, 2]
    np.testing.assert_allclose(d2.waypoints[0, 4:], [0, 0, 0, 1])  # normalised from w = 2
    assert math.isclose(float(np.linalg.norm(d1.waypoints[3, 4:])), 1.0)


def test_clouds_frames_and_scene_union(original: Path) -> None:
    ds = read_dataset(original, format="robobarista")
    handle = ds.parts[0]
    cloud = ds.clouds[handle.cloud]
    assert cloud.points.shape == (60, 3) and cloud.colors.dtype == np.uint8
    frame = part_frame(cloud.points)
    np.testing.assert_allclose(handle.origin, frame.origin)
    np.testing.assert_allclose(np.abs(handle.q), np.abs(frame.q), atol=1e-12)
    assert len(ds.clouds[ds.objects[0].cloud].points) == 300  # the scene file
    assert len(ds.clouds[ds.objects[1].cloud].points) == 30  # union of its one part
    assert ds.objects[1].meta == {"scene_cloud": "union"}
    assert handle.cloud == "clouds/obj001__handle.ply"


def test_original_converts_to_native_and_round_trips(original: Path, tmp_path: Path) -> None:
    ds = read_dataset(original)
    write_dataset(ds, tmp_path / "a")
    write_dataset(read_dataset(tmp_path / "a"), tmp_path / "b")
    for f in (tmp_path / "a").rglob("*"):
        if f.is_file():
            assert f.read_bytes() == (tmp_path / "b" / f.relative_to(tmp_path / "a")).read_bytes()


def test_fold_forms(original: Path) -> None:
    (original / "folds.json").write_text('[["obj002"], [], ["obj001"]]')
    assert [o.fold for o in read_dataset(original).objects] == [0, 2]
    (original / "folds.json").write_text('{"1": ["obj001", "obj002"]}')
    assert [o.fold for o in read_dataset(original).objects] == [1, 1]


def _expect(root: Path, path: str, line: int | None, words: str) -> None:
    with pytest.raises(DatasetError) as err:
        read_dataset(root)
    assert (err.value.path, err.value.line) == (path, line), str(err.value)
    assert words in err.value.message, str(err.value)


def test_yaml_syntax_error_names_line(original: Path) -> None:
    (original / "obj001" / "manual_make_tea.yaml").write_text(
        "steps:\n  - [handle, Push down]\n  - [spout, Hold the cup\n  - [x, y]\n"
    )
    with pytest.raises(DatasetError) as err:
        read_dataset(original)
    assert err.value.path == "obj001/manual_make_tea.yaml"
    assert err.value.line in (3, 4) and "malformed YAML" in err.value.message


def test_manual_names_unknown_part(original: Path) -> None:
    (original / "obj002" / "manual_flush.yaml").write_text(
        "steps:\n  - [flush, Push down the handle]\n  - [lid, Lift the lid]\n"
    )
    _expect(original, "obj002/manual_flush.yaml", 3, "unknown part 'lid'")


def test_malformed_folds_json(original: Path) -> None:
    (original / "folds.json").write_text('{\n  "obj001": 0,\n  "obj002": \n}\n')
    _expect(original, "folds.json", 4, "malformed JSON")


def test_object_without_fold(original: Path) -> None:
    (original / "folds.json").write_text('{"obj001": 0}')
    _expect(original, "folds.json", None, "'obj002' has no fold")


def test_fold_lists_missing_object(original: Path) -> None:
    (original / "folds.json").write_text('{"obj001": 0, "obj002": 1, "obj003": 2}')
    _expect(original, "folds.json", None, "'obj003' not found")


def test_missing_part_cloud(original: Path) -> None:
    (original / "obj001" / "pointcloud_obj001_spout.csv").unlink()
    _expect(original, "obj001/info.yaml", 4, "pointcloud_obj001_spout not found")


def test_nan_in_cloud_csv(original: Path) -> None:
    path = original / "obj002" / "pointcloud_obj002_flush.txt"
    lines = path.read_text().splitlines()
    lines[4] = "0.1,nan,0.2,1,2,3"
    path.write_text("\n".join(lines) + "\n")
    _expect(original, "obj002/pointcloud_obj002_flush.txt", 5, "NaN or infinite")


def test_short_row_in_cloud_csv(original: Path) -> None:
    path = original / "obj002" / "pointcloud_obj002_flush.txt"
    path.write_text(path.read_text() + "0.1,0.2,0.3\n")
    _expect(original, "obj002/pointcloud_obj002_flush.txt", 31, "expected 6 values")


def test_zero_quaternion_in_trajectory(original: Path) -> None:
    (original / "obj002" / "user_input" / "e5").write_text(
        "open\n[0.0, 0.0, 0.1, 0.0, 0.0, 0.0, 1.0]\nclose\n[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n"
    )
    _expect(original, "obj002/user_input/e5", 4, "zero-length quaternion")


def test_infinite_value_in_trajectory(original: Path) -> None:
    (original / "obj002" / "user_input" / "e5").write_text("[0.0, inf, 0.1, 0, 0, 0, 1]\n")
    _expect(original, "obj002/user_input/e5", 1, "NaN or infinite")


def test_unknown_word_in_trajectory(original: Path) -> None:
    (original / "obj002" / "user_input" / "e5").write_text("open\n[0, 0, 0, 0, 0, 0, 1]\ngrab\n")
    _expect(original, "obj002/user_input/e5", 3, "expected open, close, hold")


def test_missing_trajectory_file(original: Path) -> None:
    (original / "obj001" / "user_input" / "c3d4.txt").unlink()
    _expect(original, "obj001/user_input/entries.yaml", 3, "c3d4 not found")


def test_entry_names_part_without_step(original: Path) -> None:
    (original / "obj002" / "user_input" / "x.yaml").write_text(
        "entries:\n  - {part: lid, uuid: e5}\n"
    )
    _expect(original, "obj002/user_input/x.yaml", 2, "no manual step acts on part 'lid'")


def test_ambiguous_entry(original: Path) -> None:
    (original / "obj002" / "manual_clean.yaml").write_text("steps:\n  - [flush, Flush again]\n")
    (original / "obj002" / "user_input" / "x.yaml").write_text(
        "entries:\n  - {part: flush, uuid: e5}\n"
    )
    _expect(original, "obj002/user_input/x.yaml", 2, "add 'manual' and 'step'")


def test_duplicate_uuid(original: Path) -> None:
    (original / "obj002" / "user_input" / "x.yaml").write_text(
        "entries:\n  - {part: flush, uuid: a1b2}\n"
    )
    (original / "obj002" / "user_input" / "a1b2").write_text(LEVER_TRAJ)
    _expect(original, "obj002/user_input/x.yaml", 2, "duplicate uuid 'a1b2'")


def test_uuid_escaping_directory(original: Path) -> None:
    (original / "obj002" / "user_input" / "x.yaml").write_text(
        "entries:\n  - {part: flush, uuid: ../../obj001/user_input/a1b2}\n"
    )
    _expect(original, "obj002/user_input/x.yaml", 2, "not a plain file name")


def test_symlinked_cloud_leaving_directory(original: Path, tmp_path: Path) -> None:
    outside = tmp_path / "elsewhere.csv"
    outside.write_text("0,0,0,1,2,3\n")
    target = original / "obj002" / "pointcloud_obj002_flush.txt"
    target.unlink()
    target.symlink_to(outside)
    _expect(original, "obj002/pointcloud_obj002_flush.txt", None, "outside the dataset")


def test_bad_status_in_entry(original: Path) -> None:
    (original / "obj002" / "user_input" / "x.yaml").write_text(
        "entries:\n  - {part: flush, uuid: e5, status: great}\n"
    )
    _expect(original, "obj002/user_input/x.yaml", 2, "status must be one of")


def test_info_without_parts(original: Path) -> None:
    (original / "obj002" / "info.yaml").write_text("name: urinal\n")
    _expect(original, "obj002/info.yaml", 1, "missing key 'parts'")


def test_info_as_plain_list_and_whitespace_csv(original: Path) -> None:
    (original / "obj002" / "info.yaml").write_text("parts: [flush]\n")
    path = original / "obj002" / "pointcloud_obj002_flush.txt"
    rows = [r.replace(",", " ") for r in path.read_text().splitlines()]
    path.write_text("# scanned 2015\n" + "\n".join(rows) + "\n\n")
    ds = read_dataset(original)
    assert ds.objects[1].name == "obj002" and ds.objects[1].category == "obj"
    assert len(ds.clouds[ds.parts[2].cloud].points) == 30
