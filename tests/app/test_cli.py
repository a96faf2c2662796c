"""The ``robobarista`` command: help texts, import/export round trip, every bad input of issue 2.

Every bad input must exit with status 2, print ``FILE:LINE: message`` naming the file (and the
line where there is one), leave the database empty and leave no blob behind.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner

from app.cli import cli
from app.core.blobs import BlobStore
from app.core.settings import get_settings
from app.models import Demonstration, Object
from ml.dataset import write_dataset
from tests.conftest import TestDatabase, build_dataset

ROBOBARISTA = Path(sys.executable).with_name("robobarista")


@pytest.fixture(autouse=True)
def _fresh_settings(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """--database-url/--data-dir write os.environ (so subprocesses inherit them): undo that."""
    for name in ("ROBOBARISTA_DATABASE_URL", "ROBOBARISTA_DATA_DIR"):
        monkeypatch.setenv(name, "unset-by-test")
        monkeypatch.delenv(name)
    get_settings.cache_clear()
    yield
    get_settings.cache_clear()


@pytest.fixture
def run(db: TestDatabase) -> Callable[..., Any]:
    """``run(*args)``: the CLI in-process against ``db`` (blobs in ``db.tmp_path/data``)."""
    runner = CliRunner()
    env = {
        "ROBOBARISTA_DATABASE_URL": db.url,
        "ROBOBARISTA_DATA_DIR": str(db.tmp_path / "data"),
        "COLUMNS": "120",
    }

    def invoke(*args: str) -> Any:
        return runner.invoke(cli, list(args), env=env, catch_exceptions=False)

    return invoke


def _native(root: Path, n_objects: int = 1) -> Path:
    write_dataset(build_dataset(n_objects=n_objects), root)
    return root


def _blobs(db: TestDatabase) -> list[str]:
    return list(BlobStore(db.tmp_path / "data" / "blobs").keys())


def _nothing_imported(db: TestDatabase) -> None:
    assert set(db.table_rows().values()) == {0}, db.table_rows()
    assert _blobs(db) == []


# --------------------------------------------------------------------------------------------
# Help and the entry point.


@pytest.mark.parametrize(
    ("args", "words"),
    [
        ([], ["serve", "demo", "import", "export", "db"]),
        (["serve"], ["uvicorn", "--host", "--port"]),
        (["demo"], ["synthetic", "--objects", "--seed", "--if-empty"]),
        (["import"], ["all or nothing", "--format", "robobarista", "FILE:LINE"]),
        (["export"], ["dataset directory", "--format", "--overwrite"]),
        (["db"], ["upgrade", "current"]),
        (["db", "upgrade"], ["newest schema", "--revision"]),
    ],
)
def test_help_explains_each_command(args: list[str], words: list[str]) -> None:
    result = CliRunner().invoke(cli, [*args, "--help"], env={"COLUMNS": "200"})
    assert result.exit_code == 0
    for word in words:
        assert word in result.stdout, (word, result.stdout)


def test_entry_point_is_installed() -> None:
    result = subprocess.run(
        [str(ROBOBARISTA), "--help"], capture_output=True, text=True, timeout=60, check=False
    )
    assert result.returncode == 0, result.stderr
    assert "import" in result.stdout and "export" in result.stdout


# --------------------------------------------------------------------------------------------
# Round trip.


def _tree(root: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()
    }


def test_db_upgrade_and_current(run: Callable[..., Any]) -> None:
    result = run("db", "upgrade")
    assert result.exit_code == 0 and "database at revision" in result.stdout
    assert run("db", "current").stdout.strip() not in {"", "none"}


def test_import_export_import_export(
    run: Callable[..., Any], db: TestDatabase, tmp_path: Path
) -> None:
    source = _native(tmp_path / "src", n_objects=2)
    result = run("import", str(source))
    assert result.exit_code == 0, result.stderr
    assert "imported 2 objects, 4 parts, 2 manuals, 4 instructions, 8 demonstrations" in (
        result.stdout
    )
    assert (
        run("export", str(tmp_path / "e1"), "--format", "native", "--name", "tiny").exit_code == 0
    )
    refused = run("export", str(tmp_path / "e1"))
    assert refused.exit_code == 2 and "not empty" in refused.stderr

    db.reset()
    assert run("import", str(tmp_path / "e1")).exit_code == 0
    assert run("export", str(tmp_path / "e2"), "--name", "tiny").exit_code == 0
    assert _tree(tmp_path / "e1") == _tree(tmp_path / "e2")
    assert db.count(Demonstration) == 8


def test_importing_twice_is_refused_and_changes_nothing(
    run: Callable[..., Any], db: TestDatabase, tmp_path: Path
) -> None:
    source = _native(tmp_path / "src")
    assert run("import", str(source)).exit_code == 0
    before, blobs = db.table_rows(), _blobs(db)
    again = run("import", str(source))
    assert again.exit_code == 2
    assert f"{source}/objects.jsonl:1: object 'obj000' is already in the database" in again.stderr
    assert db.table_rows() == before and _blobs(db) == blobs


def _original_layout(root: Path) -> Path:
    obj = root / "obj007"
    (obj / "user_input").mkdir(parents=True)
    (root / "folds.json").write_text('{"obj007": 2}\n')
    (obj / "info.yaml").write_text(
        "name: kettle 7\nparts:\n  lid: {name: lid handle, label: handle}\n"
    )
    (obj / "manual_boil.yaml").write_text("title: Boil water\nsteps:\n  - [lid, Open the lid]\n")
    rng = np.random.default_rng(3)
    rows = [
        f"{x:.5f},{y:.5f},{z:.5f},{r},{g},{b}"
        for (x, y, z), (r, g, b) in zip(
            rng.normal(size=(40, 3)) * [0.05, 0.01, 0.01] + [0.1, 0.0, 0.3],
            rng.integers(0, 256, size=(40, 3)),
            strict=True,
        )
    ]
    (obj / "pointcloud_obj007_lid.csv").write_text("\n".join(rows) + "\n")
    (obj / "user_input" / "entries.yaml").write_text(
        "entries:\n  - {part: lid, uuid: u1, worker: w9}\n"
    )
    (obj / "user_input" / "u1").write_text(
        "open\n[0.0, 0.0, 0.1, 0.0, 0.0, 0.0, 1.0]\nclose\n[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]\n"
        "[0.0, 0.05, 0.05, 0.0, 0.0, 0.0, 1.0]\nopen\n"
    )
    return root


def test_imports_the_original_layout(
    run: Callable[..., Any], db: TestDatabase, tmp_path: Path
) -> None:
    root = _original_layout(tmp_path / "orig")
    result = run("import", str(root))  # --format auto detects folds.json
    assert result.exit_code == 0, result.stderr
    assert "imported 1 objects, 1 parts, 1 manuals, 1 instructions, 1 demonstrations" in (
        result.stdout
    )
    with db.session() as s:
        obj = s.query(Object).one()
        assert (obj.key, obj.name, obj.fold) == ("obj007", "kettle 7", 2)
        assert obj.parts[0].label == "handle"
        demo = s.query(Demonstration).one()
        assert demo.key == "u1" and demo.worker is not None
        assert [row[0] for row in demo.waypoints] == [0, 1, 1, 0]
    forced = run("import", str(_native(tmp_path / "n")), "--format", "robobarista")
    assert forced.exit_code == 2 and "folds.json" in forced.stderr


# --------------------------------------------------------------------------------------------
# Every bad input: exit 2, FILE:LINE: message, nothing imported, no blob left.


def _edit_line(path: Path, line: int, change: Callable[[dict[str, Any]], None]) -> None:
    lines = path.read_text().splitlines()
    record = json.loads(lines[line - 1])
    change(record)
    lines[line - 1] = json.dumps(record, sort_keys=True)
    path.write_text("\n".join(lines) + "\n")


def _raw_line(path: Path, line: int, old: str, new: str) -> None:
    lines = path.read_text().splitlines()
    assert old in lines[line - 1]
    lines[line - 1] = lines[line - 1].replace(old, new, 1)
    path.write_text("\n".join(lines) + "\n")


def _missing_file(root: Path) -> str:
    (root / "parts.jsonl").unlink()
    return "parts.jsonl: file not found"


def _missing_cloud(root: Path) -> str:
    (root / "clouds" / "obj000_p1.ply").unlink()
    return "parts.jsonl:2: cloud 'clouds/obj000_p1.ply': file not found"


def _nan(root: Path) -> str:
    _raw_line(root / "demonstrations.jsonl", 3, '"t": [', '"t": [NaN, ')
    return "demonstrations.jsonl:3:"


def _infinite(root: Path) -> str:
    _raw_line(root / "parts.jsonl", 2, '"origin": [', '"origin": [1e999, ')
    return "parts.jsonl:2:"


def _nan_in_cloud(root: Path) -> str:
    from plyfile import PlyData, PlyElement

    vertex = np.zeros(
        5,
        dtype=[
            ("x", "<f4"),
            ("y", "<f4"),
            ("z", "<f4"),
            ("red", "u1"),
            ("green", "u1"),
            ("blue", "u1"),
        ],
    )
    vertex["y"][3] = math.inf
    PlyData([PlyElement.describe(vertex, "vertex")], byte_order="<").write(
        str(root / "clouds" / "obj000_p0.ply")
    )
    return "clouds/obj000_p0.ply: point 3 has a NaN or infinite coordinate"


def _zero_quaternion(root: Path) -> str:
    _edit_line(root / "parts.jsonl", 1, lambda r: r["frame"].update(q=[0.0, 0.0, 0.0, 0.0]))
    return "parts.jsonl:1: zero-length quaternion"


def _zero_quaternion_in_waypoint(root: Path) -> str:
    _edit_line(root / "demonstrations.jsonl", 4, lambda r: r["waypoints"][1].update(q=[0, 0, 0, 0]))
    return "demonstrations.jsonl:4: zero-length quaternion"


def _unknown_part(root: Path) -> str:
    _edit_line(root / "instructions.jsonl", 2, lambda r: r.update(part="obj000/p9"))
    return "instructions.jsonl:2: instruction 'obj000/m1/s2' names unknown part 'obj000/p9'"


def _dotdot(root: Path) -> str:
    (root.parent / "outside.ply").write_bytes((root / "clouds" / "obj000.ply").read_bytes())
    _edit_line(root / "objects.jsonl", 1, lambda r: r.update(cloud="../outside.ply"))
    return "objects.jsonl:1: cloud '../outside.ply' escapes"


def _absolute(root: Path) -> str:
    target = root.parent / "abs.ply"
    target.write_bytes((root / "clouds" / "obj000.ply").read_bytes())
    _edit_line(root / "objects.jsonl", 1, lambda r: r.update(cloud=str(target)))
    return "objects.jsonl:1: cloud '/"


def _symlink(root: Path) -> str:
    outside = root.parent / "elsewhere.ply"
    cloud = root / "clouds" / "obj000.ply"
    outside.write_bytes(cloud.read_bytes())
    cloud.unlink()
    cloud.symlink_to(outside)
    return "objects.jsonl:1: cloud 'clouds/obj000.ply' resolves outside the dataset directory"


def _malformed_json(root: Path) -> str:
    _raw_line(root / "instructions.jsonl", 2, '"step": 2', '"step": 2,,')
    return "instructions.jsonl:2: malformed JSON"


def _malformed_header(root: Path) -> str:
    (root / "dataset.json").write_text('{"format": "robobarista-dataset",\n "version": 1\n')
    return "dataset.json:3: malformed JSON"


BAD_NATIVE = [
    _missing_file,
    _missing_cloud,
    _nan,
    _infinite,
    _nan_in_cloud,
    _zero_quaternion,
    _zero_quaternion_in_waypoint,
    _unknown_part,
    _dotdot,
    _absolute,
    _symlink,
    _malformed_json,
    _malformed_header,
]


@pytest.mark.parametrize("corrupt", BAD_NATIVE, ids=lambda f: f.__name__.strip("_"))
def test_bad_native_input(
    corrupt: Callable[[Path], str], run: Callable[..., Any], db: TestDatabase, tmp_path: Path
) -> None:
    root = _native(tmp_path / "ds")
    expected = corrupt(root)
    result = run("import", str(root))
    assert result.exit_code == 2, result.stdout
    first = result.stderr.strip().splitlines()[0]
    assert first.startswith(f"{root}/"), first
    assert expected in first, first
    assert "nothing was imported" in result.stderr
    _nothing_imported(db)


def _bad_yaml(root: Path) -> str:
    (root / "obj007" / "info.yaml").write_text("name: kettle 7\nparts:\n  lid: [unclosed\n")
    return "obj007/info.yaml:4: malformed YAML"


def _yaml_unknown_part(root: Path) -> str:
    (root / "obj007" / "manual_boil.yaml").write_text(
        "steps:\n  - [lid, Open]\n  - [spout, Pour]\n"
    )
    return "obj007/manual_boil.yaml:3:"


def _bad_trajectory(root: Path) -> str:
    (root / "obj007" / "user_input" / "u1").write_text(
        "open\n[0.0, 0.0, 0.1, 0.0, 0.0, 0.0, 0.0]\n"
    )
    return "obj007/user_input/u1:2:"


@pytest.mark.parametrize(
    "corrupt", [_bad_yaml, _yaml_unknown_part, _bad_trajectory], ids=lambda f: f.__name__
)
def test_bad_original_input(
    corrupt: Callable[[Path], str], run: Callable[..., Any], db: TestDatabase, tmp_path: Path
) -> None:
    root = _original_layout(tmp_path / "orig")
    expected = corrupt(root)
    result = run("import", str(root))
    assert result.exit_code == 2, result.stdout
    first = result.stderr.strip().splitlines()[0]
    assert first.startswith(f"{root}/{expected}"), first
    _nothing_imported(db)


def test_missing_directory(run: Callable[..., Any], db: TestDatabase, tmp_path: Path) -> None:
    result = run("import", str(tmp_path / "nope"))
    assert result.exit_code == 2
    assert "nope" in result.stderr and "not found" in result.stderr
    _nothing_imported(db)


def test_bad_input_through_the_real_executable(db: TestDatabase, tmp_path: Path) -> None:
    root = _native(tmp_path / "ds")
    expected = _unknown_part(root)
    env = {
        **os.environ,
        "ROBOBARISTA_DATABASE_URL": db.url,
        "ROBOBARISTA_DATA_DIR": str(tmp_path / "data"),
    }
    result = subprocess.run(
        [str(ROBOBARISTA), "import", str(root)],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
        check=False,
    )
    assert result.returncode == 2
    assert f"{root}/{expected}" in result.stderr
    _nothing_imported(db)


# --------------------------------------------------------------------------------------------
# demo


def test_demo_imports_a_synthetic_dataset_once(run: Callable[..., Any], db: TestDatabase) -> None:
    result = run("demo", "--objects", "2", "--seed", "3")
    assert result.exit_code == 0, result.stderr
    assert db.count(Object) == 2
    assert db.count(Demonstration) > 0
    again = run("demo", "--objects", "2", "--seed", "3", "--if-empty")
    assert again.exit_code == 0 and "nothing to do" in again.stdout
    assert db.count(Object) == 2


# --------------------------------------------------------------------------------------------
# serve


def test_serve_migrates_a_fresh_database_and_answers(tmp_path: Path) -> None:
    """The real command in its own process: start-up runs `upgrade head`, then /healthz is ok."""
    import socket
    import time

    import httpx

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    env = {
        **os.environ,
        "ROBOBARISTA_DATABASE_URL": f"sqlite:///{tmp_path}/fresh/db.sqlite3",
        "ROBOBARISTA_DATA_DIR": str(tmp_path / "data"),
        "ROBOBARISTA_LOG_LEVEL": "warning",
    }
    proc = subprocess.Popen(
        [str(ROBOBARISTA), "serve", "--port", str(port)],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        deadline = time.monotonic() + 60
        while True:
            assert proc.poll() is None, proc.communicate()[0]
            try:
                response = httpx.get(f"http://127.0.0.1:{port}/healthz", timeout=2)
                break
            except httpx.TransportError:
                assert time.monotonic() < deadline, "serve did not answer within 60 s"
                time.sleep(0.2)
        assert response.status_code == 200
        assert response.json()["revision"]
        assert httpx.get(f"http://127.0.0.1:{port}/api/v1/objects").json()["total"] == 0
    finally:
        proc.terminate()
        proc.wait(timeout=20)


def test_unreachable_database_is_one_clear_line() -> None:
    url = "postgresql+psycopg://postgres:hunter2@127.0.0.1:1/nowhere"
    result = CliRunner().invoke(cli, ["--database-url", url, "db", "upgrade"])
    assert result.exit_code == 1
    assert "cannot reach the database postgresql+psycopg://postgres:***@127.0.0.1:1" in (
        result.stderr
    )
    assert "hunter2" not in result.stderr
