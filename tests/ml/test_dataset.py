"""Dataset directory format v1: deterministic round trip and every bad-input case (issue 2)."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

from ml.dataset import (
    Articulation,
    Cloud,
    Dataset,
    DatasetError,
    DemonstrationRec,
    InstructionRec,
    ObjectRec,
    PartRec,
    read_dataset,
    read_ply,
    write_dataset,
    write_ply,
)


def _cloud(n: int, seed: int) -> Cloud:
    rng = np.random.default_rng(seed)
    return Cloud(
        rng.normal(size=(n, 3)).astype(np.float32) * 0.1,
        rng.integers(0, 256, size=(n, 3), dtype=np.uint8),
    )


def small_dataset() -> Dataset:
    """Two objects, three parts, three instructions, four demonstrations; odd floats on purpose."""
    s = math.sqrt(0.5)
    traj = np.array(
        [
            [0, 0.1, 0.0, 0.05, 0, 0, 0, 1],
            [1, 0.0, 0.0, 0.0, 0, 0, s, s],
            [2, 0.0, 0.0, -0.03, 0, 0, s, s],
            [0, 1 / 3, 0.2, 0.1, 0.1, 0.2, 0.3, 0.9273618495495703],
        ],
        dtype=np.float64,
    )
    objects = [
        ObjectRec("obj1", "espresso machine 1", "espresso_machine", 0, "clouds/obj1.ply"),
        ObjectRec("obj2", "urinal 1", "urinal", 1, "clouds/obj2.ply", meta={"note": "ünï"}),
    ]
    parts = [
        PartRec(
            "obj1/p1",
            "obj1",
            "steam lever",
            "lever",
            "clouds/obj1_p1.ply",
            (0.1, 0.2, 0.30000000000000004),
            (0.0, 0.0, s, s),
            Articulation("revolute", (0.0, 1.0, 0.0), (0.1, 0.2, 0.3), (-0.5, 0.0)),
            "meshes/obj1_p1.glb",
        ),
        PartRec(
            "obj1/p2",
            "obj1",
            "nozzle",
            None,
            "clouds/obj1_p2.ply",
            (0.0, 0.0, 0.0),
            (0.0, 0.0, 0.0, 1.0),
        ),
        PartRec(
            "obj2/p1",
            "obj2",
            "flush handle",
            "lever",
            "clouds/obj2_p1.ply",
            (1e-7, 2.5, 3.0),
            (0.5, 0.5, 0.5, 0.5),
            meta={"k": [1, 2]},
        ),
    ]
    instructions = [
        InstructionRec(
            "obj1/m1/s1", "obj1", "obj1/m1", "Make tea", 1, "Push down the lever", "obj1/p1"
        ),
        InstructionRec(
            "obj1/m1/s2",
            "obj1",
            "obj1/m1",
            "Make tea",
            2,
            "Hold the cup under the nozzle",
            "obj1/p2",
        ),
        InstructionRec(
            "obj2/m1/s1", "obj2", "obj2/m1", "Flush", 1, "Push the handle down", "obj2/p1"
        ),
    ]
    demos = [
        DemonstrationRec(
            "d1", "obj1/m1/s1", "expert", None, "accepted", "2026-12-14T02:00:00Z", traj
        ),
        DemonstrationRec(
            "d2",
            "obj1/m1/s1",
            "crowd",
            "w1",
            "pending",
            "2026-12-14T02:00:01Z",
            traj[:2].copy(),
            meta={"noise": None},
        ),
        DemonstrationRec(
            "d3",
            "obj1/m1/s2",
            "crowd",
            "w2",
            "flagged",
            "2026-12-14T02:00:02Z",
            traj[1:].copy(),
            meta={"noise": "wrong_axis"},
        ),
        DemonstrationRec(
            "d4", "obj2/m1/s1", "model", None, "rejected", "2026-12-14T02:00:03Z", traj.copy()
        ),
    ]
    clouds = {
        "clouds/obj1.ply": _cloud(50, 1),
        "clouds/obj2.ply": _cloud(40, 2),
        "clouds/obj1_p1.ply": _cloud(10, 3),
        "clouds/obj1_p2.ply": _cloud(7, 4),
        "clouds/obj2_p1.ply": _cloud(1, 5),
    }
    return Dataset(
        "tiny",
        objects,
        parts,
        instructions,
        demos,
        clouds,
        {"meshes/obj1_p1.glb": b"glTF\x02\x00fake"},
        "test",
    )


def _tree(root: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()
    }


@pytest.fixture()
def written(tmp_path: Path) -> Path:
    out = tmp_path / "ds"
    write_dataset(small_dataset(), out)
    return out


def test_round_trip_is_byte_identical(tmp_path: Path, written: Path) -> None:
    ds = read_dataset(written)
    again = tmp_path / "again"
    write_dataset(ds, again)
    assert _tree(written) == _tree(again)
    assert set(_tree(written)) == {
        "dataset.json",
        "objects.jsonl",
        "parts.jsonl",
        "instructions.jsonl",
        "demonstrations.jsonl",
        "clouds/obj1.ply",
        "clouds/obj2.ply",
        "clouds/obj1_p1.ply",
        "clouds/obj1_p2.ply",
        "clouds/obj2_p1.ply",
        "meshes/obj1_p1.glb",
    }


def test_round_trip_keeps_values(written: Path) -> None:
    ref = small_dataset()
    ds = read_dataset(written)
    assert [o.id for o in ds.objects] == ["obj1", "obj2"]
    assert ds.objects[1].meta == {"note": "ünï"}
    assert ds.parts[0].articulation == ref.parts[0].articulation
    assert ds.parts[0].origin == ref.parts[0].origin
    assert ds.parts[1].label is None and ds.parts[1].articulation is None
    np.testing.assert_array_equal(ds.demonstrations[0].waypoints, ref.demonstrations[0].waypoints)
    assert ds.demonstrations[2].meta == {"noise": "wrong_axis"}
    for key, cloud in ref.clouds.items():
        np.testing.assert_array_equal(ds.clouds[key].points, cloud.points)
        np.testing.assert_array_equal(ds.clouds[key].colors, cloud.colors)
    assert ds.meshes == ref.meshes and ds.name == "tiny" and ds.generator == "test"
    assert read_dataset(written, format="native").parts[2].meta == {"k": [1, 2]}


def test_lines_are_sorted_json(written: Path) -> None:
    for line in (written / "parts.jsonl").read_text().splitlines():
        obj = json.loads(line)
        assert list(obj) == sorted(obj)
    assert (written / "dataset.json").read_text().count("\n") == 1


def test_unnormalised_quaternion_is_canonicalised_once(tmp_path: Path) -> None:
    ds = small_dataset()
    ds.demonstrations[0].waypoints[:, 4:8] *= 3.0
    ds.parts[1].q = (0.0, 0.0, 0.0, 2.0)
    write_dataset(ds, tmp_path / "a")
    back = read_dataset(tmp_path / "a")
    assert back.parts[1].q == (0.0, 0.0, 0.0, 1.0)
    assert np.allclose(np.linalg.norm(back.demonstrations[0].waypoints[:, 4:8], axis=1), 1.0)
    write_dataset(back, tmp_path / "b")
    assert _tree(tmp_path / "a") == _tree(tmp_path / "b")


def test_world_frame_demonstration_is_converted(written: Path) -> None:
    # obj1/p1's frame: origin (0.1, 0.2, 0.3), 90 degrees about z.
    lines = (written / "demonstrations.jsonl").read_text().splitlines()
    d = json.loads(lines[0])
    d["frame"] = "world"
    d["waypoints"] = [{"gripper": "open", "t": [0.1, 0.3, 0.3], "q": [0, 0, 0, 1]}]
    lines[0] = json.dumps(d)
    (written / "demonstrations.jsonl").write_text("\n".join(lines) + "\n")
    wp = read_dataset(written).demonstrations[0].waypoints
    np.testing.assert_allclose(wp[0, 1:4], [0.1, 0.0, 0.0], atol=1e-12)  # world +y = part +x
    s = math.sqrt(0.5)
    assert np.allclose(np.abs(wp[0, 4:8]), [0, 0, s, s])


def test_ply_round_trip_and_ascii(tmp_path: Path) -> None:
    cloud = _cloud(25, 9)
    write_ply(cloud, tmp_path / "c.ply")
    assert (tmp_path / "c.ply").read_bytes().startswith(b"ply\nformat binary_little_endian 1.0\n")
    back = read_ply(tmp_path / "c.ply")
    np.testing.assert_array_equal(back.points, cloud.points)
    np.testing.assert_array_equal(back.colors, cloud.colors)
    (tmp_path / "a.ply").write_text(
        "ply\nformat ascii 1.0\nelement vertex 2\nproperty double x\nproperty double y\n"
        "property double z\nend_header\n1 2 3\n4 5 6\n"
    )
    ascii_cloud = read_ply(tmp_path / "a.ply")
    assert ascii_cloud.points.dtype == np.float32 and ascii_cloud.colors.tolist()[0] == [128] * 3


def test_write_refuses_non_empty_directory(tmp_path: Path, written: Path) -> None:
    with pytest.raises(ValueError, match="not empty"):
        write_dataset(small_dataset(), written)
    (written / "clouds" / "stale.ply").write_bytes(b"x")
    write_dataset(small_dataset(), written, overwrite=True)
    assert not (written / "clouds" / "stale.ply").exists()


def test_writer_checks_references(tmp_path: Path) -> None:
    ds = small_dataset()
    ds.instructions[2].part = "obj1/p9"
    with pytest.raises(DatasetError) as err:
        write_dataset(ds, tmp_path / "x")
    assert (err.value.path, err.value.line) == ("instructions.jsonl", 3)
    assert not (tmp_path / "x").exists()


# ---------------------------------------------------------------------------------------------
# Bad input: each names the file and line and returns nothing.


def _edit_line(root: Path, rel: str, line: int, change) -> None:  # type: ignore[no-untyped-def]
    lines = (root / rel).read_text().splitlines()
    obj = json.loads(lines[line - 1])
    change(obj)
    lines[line - 1] = json.dumps(obj)
    (root / rel).write_text("\n".join(lines) + "\n")


def _raw_line(root: Path, rel: str, line: int, text: str) -> None:
    lines = (root / rel).read_text().splitlines()
    lines[line - 1] = text
    (root / rel).write_text("\n".join(lines) + "\n")


def _expect(root: Path, path: str, line: int | None, words: str) -> None:
    with pytest.raises(DatasetError) as err:
        read_dataset(root)
    assert err.value.path == path, str(err.value)
    assert err.value.line == line, str(err.value)
    assert words in err.value.message, str(err.value)
    assert str(err.value).startswith(f"{path}:{line}" if line else path)


@pytest.mark.parametrize(
    "missing",
    ["dataset.json", "objects.jsonl", "parts.jsonl", "instructions.jsonl", "demonstrations.jsonl"],
)
def test_missing_top_level_file(written: Path, missing: str) -> None:
    (written / missing).unlink()
    _expect(written, missing, None, "file not found")


def test_missing_cloud_file(written: Path) -> None:
    (written / "clouds" / "obj1_p2.ply").unlink()
    _expect(written, "parts.jsonl", 2, "file not found")


def test_malformed_json(written: Path) -> None:
    _raw_line(written, "parts.jsonl", 2, '{"id": "obj1/p2", "object": ')
    _expect(written, "parts.jsonl", 2, "malformed JSON")


def test_malformed_header_reports_its_line(written: Path) -> None:
    (written / "dataset.json").write_text('{\n  "format": "robobarista-dataset",\n  "version": }\n')
    _expect(written, "dataset.json", 3, "malformed JSON")


def test_blank_line(written: Path) -> None:
    text = (written / "objects.jsonl").read_text()
    (written / "objects.jsonl").write_text(text.replace("\n", "\n\n", 1))
    _expect(written, "objects.jsonl", 2, "blank line")


def test_unknown_and_missing_keys(written: Path) -> None:
    _edit_line(written, "objects.jsonl", 2, lambda o: o.update(colour="red"))
    _expect(written, "objects.jsonl", 2, "unknown key(s) colour")
    _edit_line(written, "objects.jsonl", 2, lambda o: (o.pop("colour"), o.pop("fold")))
    _expect(written, "objects.jsonl", 2, "missing key(s) fold")


def test_duplicate_id(written: Path) -> None:
    _edit_line(written, "demonstrations.jsonl", 3, lambda d: d.update(id="d1"))
    _expect(written, "demonstrations.jsonl", 3, "duplicate id 'd1'")


def test_instruction_names_unknown_part(written: Path) -> None:
    _edit_line(written, "instructions.jsonl", 2, lambda d: d.update(part="obj1/nope"))
    _expect(written, "instructions.jsonl", 2, "unknown part 'obj1/nope'")


def test_instruction_names_part_of_other_object(written: Path) -> None:
    _edit_line(written, "instructions.jsonl", 3, lambda d: d.update(part="obj1/p1"))
    _expect(written, "instructions.jsonl", 3, "belongs to object 'obj1'")


def test_demonstration_names_unknown_instruction(written: Path) -> None:
    _edit_line(written, "demonstrations.jsonl", 4, lambda d: d.update(instruction="zzz"))
    _expect(written, "demonstrations.jsonl", 4, "unknown instruction 'zzz'")


def test_part_names_unknown_object(written: Path) -> None:
    _edit_line(written, "parts.jsonl", 3, lambda d: d.update(object="obj9"))
    _expect(written, "parts.jsonl", 3, "unknown object 'obj9'")


@pytest.mark.parametrize("token", ["NaN", "Infinity", "-Infinity", "1e999"])
def test_nan_or_infinite_number(written: Path, token: str) -> None:
    text = (written / "demonstrations.jsonl").read_text().splitlines()
    text[1] = text[1].replace('"t": [', f'"t": [{token}, ', 1).replace(", 0.0, 0.0]", ", 0.0]", 1)
    (written / "demonstrations.jsonl").write_text("\n".join(text) + "\n")
    with pytest.raises(DatasetError) as err:
        read_dataset(written)
    assert (err.value.path, err.value.line) == ("demonstrations.jsonl", 2)
    assert "finite" in err.value.message or "not allowed" in err.value.message


def test_nan_in_cloud(written: Path) -> None:
    cloud = _cloud(5, 0)
    cloud.points[3, 1] = np.nan
    os.remove(written / "clouds" / "obj2.ply")
    from plyfile import PlyData, PlyElement

    v = np.zeros(5, dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4")])
    v["x"], v["y"], v["z"] = cloud.points.T
    PlyData([PlyElement.describe(v, "vertex")]).write(str(written / "clouds" / "obj2.ply"))
    _expect(written, "clouds/obj2.ply", None, "point 3 has a NaN")


def test_corrupt_ply(written: Path) -> None:
    (written / "clouds" / "obj1.ply").write_bytes(b"ply\nformat binary_little_endian 1.0\nxx")
    _expect(written, "clouds/obj1.ply", None, "not a readable PLY")


def test_zero_length_quaternion(written: Path) -> None:
    def zero(d: dict) -> None:  # type: ignore[type-arg]
        d["waypoints"][1]["q"] = [0, 0, 0, 0]

    _edit_line(written, "demonstrations.jsonl", 1, zero)
    _expect(written, "demonstrations.jsonl", 1, "zero-length quaternion")


def test_zero_length_part_frame(written: Path) -> None:
    _edit_line(written, "parts.jsonl", 1, lambda d: d["frame"].update(q=[0.0, 0.0, 0.0, 0.0]))
    _expect(written, "parts.jsonl", 1, "zero-length quaternion")


@pytest.mark.parametrize(
    ("rel", "line", "change", "words"),
    [
        ("demonstrations.jsonl", 2, lambda d: d["waypoints"][0].update(gripper="grip"), "gripper"),
        ("demonstrations.jsonl", 2, lambda d: d.update(source="robot"), "source"),
        ("demonstrations.jsonl", 2, lambda d: d.update(status="ok"), "status"),
        ("demonstrations.jsonl", 2, lambda d: d.update(frame="camera"), "frame"),
        ("demonstrations.jsonl", 2, lambda d: d.update(created="yesterday"), "ISO 8601"),
        ("demonstrations.jsonl", 2, lambda d: d.update(waypoints=[]), "non-empty"),
        ("parts.jsonl", 1, lambda d: d["articulation"].update(type="ball"), "articulation.type"),
        ("parts.jsonl", 1, lambda d: d["articulation"].update(limits=[1, 0]), "lo <= hi"),
        ("objects.jsonl", 1, lambda d: d.update(fold=-1), "fold"),
        ("objects.jsonl", 1, lambda d: d.update(fold=1.5), "fold"),
        ("instructions.jsonl", 1, lambda d: d.update(step=0), "step"),
        ("instructions.jsonl", 2, lambda d: d.update(step=1), "step 1 twice"),
    ],
)
def test_bad_values(written: Path, rel: str, line: int, change, words: str) -> None:  # type: ignore[no-untyped-def]
    _edit_line(written, rel, line, change)
    _expect(written, rel, line, words)


@pytest.mark.parametrize(
    "bad", ["../outside.ply", "/etc/passwd", "clouds/../../x.ply", "clouds\\obj1.ply"]
)
def test_path_escaping_directory(written: Path, bad: str) -> None:
    _edit_line(written, "objects.jsonl", 2, lambda d: d.update(cloud=bad))
    _expect(written, "objects.jsonl", 2, "path")


def test_symlink_leaving_directory(tmp_path: Path, written: Path) -> None:
    outside = tmp_path / "outside.ply"
    write_ply(_cloud(3, 0), outside)
    (written / "clouds" / "obj2.ply").unlink()
    (written / "clouds" / "obj2.ply").symlink_to(outside)
    _expect(written, "objects.jsonl", 2, "outside the dataset directory")


def test_symlinked_jsonl_leaving_directory(tmp_path: Path, written: Path) -> None:
    outside = tmp_path / "objects.jsonl"
    outside.write_bytes((written / "objects.jsonl").read_bytes())
    (written / "objects.jsonl").unlink()
    (written / "objects.jsonl").symlink_to(outside)
    _expect(written, "objects.jsonl", None, "outside the dataset directory")


def test_header_checks(written: Path) -> None:
    (written / "dataset.json").write_text(
        '{"format": "robobarista-dataset", "version": 2, "units": "m", "up": "+z"}\n'
    )
    _expect(written, "dataset.json", 1, "unsupported version")
    (written / "dataset.json").write_text(
        '{"format": "robobarista-dataset", "version": 1, "units": "mm", "up": "+z"}\n'
    )
    _expect(written, "dataset.json", 1, "units")


def test_not_a_directory(tmp_path: Path) -> None:
    with pytest.raises(DatasetError, match="not found"):
        read_dataset(tmp_path / "nothing")
    with pytest.raises(ValueError, match="format"):
        read_dataset(tmp_path, format="csv")


def test_writer_takes_numpy_integers_and_rejects_unserialisable_meta(tmp_path: Path) -> None:
    ds = small_dataset()
    ds.objects[0].fold = np.int64(3)  # type: ignore[assignment]
    ds.instructions[0].step = np.int64(1)  # type: ignore[assignment]
    write_dataset(ds, tmp_path / "a")
    back = read_dataset(tmp_path / "a")
    assert back.objects[0].fold == 3 and type(back.objects[0].fold) is int
    ds.demonstrations[1].meta = {"score": np.float32(0.5)}
    with pytest.raises(DatasetError) as err:
        write_dataset(ds, tmp_path / "b")
    assert (err.value.path, err.value.line) == ("demonstrations.jsonl", 2)
    assert not (tmp_path / "b").exists()
