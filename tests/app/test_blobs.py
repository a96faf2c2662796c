"""Content-addressed blob store: naming, atomic idempotent writes, batches that undo."""

from __future__ import annotations

import gzip
import hashlib
from pathlib import Path

import numpy as np
import pytest

from app.core import cloud_wire
from app.core.blobs import BlobNotFound, BlobStore


def _files(root: Path) -> list[Path]:
    return sorted(p for p in root.rglob("*") if p.is_file())


def test_put_names_by_sha256_and_is_idempotent(tmp_path: Path) -> None:
    store = BlobStore(tmp_path / "blobs")
    key, created = store.put(b"hello")
    assert key == hashlib.sha256(b"hello").hexdigest()
    assert created
    assert store.path(key) == tmp_path / "blobs" / key[:2] / key
    assert store.read(key) == b"hello"
    again, created_again = store.put(b"hello")
    assert (again, created_again) == (key, False)
    assert list(store.keys()) == [key]
    assert not any((tmp_path / "blobs" / "tmp").iterdir())  # no temp file left behind


def test_rejects_keys_that_are_not_digests(tmp_path: Path) -> None:
    store = BlobStore(tmp_path)
    for bad in ("../etc/passwd", "A" * 64, "abc", "0" * 63 + "/"):
        with pytest.raises(ValueError, match="not a blob key"):
            store.path(bad)
    with pytest.raises(BlobNotFound):
        store.read("0" * 64)


def test_failed_write_leaves_nothing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    store = BlobStore(tmp_path / "blobs")

    def broken_replace(src: str, dst: str) -> None:
        raise OSError("disk full")

    monkeypatch.setattr("app.core.blobs.os.replace", broken_replace)
    with pytest.raises(OSError, match="disk full"):
        store.put(b"data")
    assert [p for p in _files(tmp_path) if p.parent.name != "tmp"] == []
    assert list((tmp_path / "blobs" / "tmp").iterdir()) == []


def test_batch_discards_only_what_it_created(tmp_path: Path) -> None:
    store = BlobStore(tmp_path)
    old, _ = store.put(b"existing")
    batch = store.batch()
    assert batch.put(b"existing") == old
    new1 = batch.put(b"new one")
    new2 = batch.put(b"new two")
    assert batch.created == [new1, new2]
    batch.discard(keep=[new2])
    assert store.exists(old) and store.exists(new2) and not store.exists(new1)


def test_gzip_variant_is_deterministic(tmp_path: Path) -> None:
    store = BlobStore(tmp_path)
    key, _ = store.put(b"abc" * 1000)
    path = store.gzip_variant(key)
    first = path.read_bytes()
    assert gzip.decompress(first) == b"abc" * 1000
    path.unlink()
    assert store.gzip_variant(key).read_bytes() == first
    store.delete(key)
    assert not store.exists(key) and not path.exists()


def test_cloud_wire_round_trip() -> None:
    rng = np.random.default_rng(1)
    points = rng.normal(size=(7, 3)).astype(np.float32)
    colors = rng.integers(0, 256, size=(7, 3), dtype=np.uint8)
    data = cloud_wire.encode(points, colors)
    assert len(data) == 7 * cloud_wire.BYTES_PER_POINT
    assert data[:4] == points[0, 0].astype("<f4").tobytes()  # little-endian x of point 0
    assert data[12 * 7 : 12 * 7 + 3] == colors[0].tobytes()
    back_points, back_colors = cloud_wire.decode(data)
    np.testing.assert_array_equal(back_points, points)
    np.testing.assert_array_equal(back_colors, colors)
    with pytest.raises(ValueError, match="multiple of 15"):
        cloud_wire.decode(data[:-1])
    with pytest.raises(ValueError, match="NaN"):
        cloud_wire.encode(np.full((1, 3), np.nan), np.zeros((1, 3), np.uint8))
    with pytest.raises(ValueError, match="uint8"):
        cloud_wire.encode(points, colors.astype(np.int64))
