"""Content-addressed blob store: immutable files named by the sha256 of their bytes.

Layout: ``ROOT/ab/abcdef...`` (two-character fan-out), ``ROOT/tmp/`` for writes in progress and
``ROOT/gzip/`` for lazily made gzip variants of served blobs. ``ROOT`` is ``DATA_DIR/blobs``.

* Writes are atomic: bytes go to a temporary file in the same file system, are fsync'ed, then
  renamed into place (and the directory fsync'ed), so a crash never leaves a half-written blob
  under its final name, and readers never see one.
* Content addressing makes writes idempotent and lets rows share blobs; the ``blobs`` table
  (app/models.py) is the index, and rows reference it by foreign key.
* A :class:`BlobBatch` remembers which files *it* created, so an import that fails can remove
  exactly those (and never a blob that existed before).
"""

from __future__ import annotations

import gzip
import hashlib
import os
import re
import tempfile
from collections.abc import Iterable
from pathlib import Path

_SHA256 = re.compile(r"^[0-9a-f]{64}$")
GZIP_LEVEL = 6


class BlobNotFound(KeyError):
    """No blob with this digest in the store."""


def sha256_hex(data: bytes) -> str:
    """The hex sha256 digest of ``data`` (the blob's name)."""
    return hashlib.sha256(data).hexdigest()


def is_blob_key(key: str) -> bool:
    """True when ``key`` looks like a blob name (64 lower-case hex digits)."""
    return bool(_SHA256.match(key))


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


class BlobStore:
    """Immutable files under ``root`` addressed by sha256."""

    def __init__(self, root: Path) -> None:
        self.root = Path(root)

    def path(self, key: str) -> Path:
        """Where blob ``key`` lives (whether or not it exists). Rejects anything but a digest."""
        if not is_blob_key(key):
            raise ValueError(f"not a blob key (64 hex digits): {key!r}")
        return self.root / key[:2] / key

    def exists(self, key: str) -> bool:
        return self.path(key).is_file()

    def read(self, key: str) -> bytes:
        """The bytes of blob ``key``; :class:`BlobNotFound` if it is missing."""
        try:
            return self.path(key).read_bytes()
        except FileNotFoundError:
            raise BlobNotFound(key) from None

    def _atomic_write(self, target: Path, data: bytes) -> None:
        tmp_dir = self.root / "tmp"
        tmp_dir.mkdir(parents=True, exist_ok=True)
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(dir=tmp_dir, prefix="w-")
        try:
            with os.fdopen(fd, "wb") as handle:
                handle.write(data)
                handle.flush()
                os.fsync(handle.fileno())
            os.replace(tmp_name, target)
        except BaseException:
            Path(tmp_name).unlink(missing_ok=True)
            raise
        _fsync_dir(target.parent)

    def put(self, data: bytes) -> tuple[str, bool]:
        """Store ``data``; returns ``(key, created)`` where ``created`` is False if it existed."""
        key = sha256_hex(data)
        target = self.path(key)
        if target.is_file():
            return key, False
        self._atomic_write(target, data)
        return key, True

    def delete(self, key: str) -> None:
        """Remove blob ``key`` and its gzip variant (missing files are fine)."""
        self.path(key).unlink(missing_ok=True)
        self.gzip_path(key).unlink(missing_ok=True)

    def gzip_path(self, key: str) -> Path:
        """Where the gzip variant of ``key`` is cached (see :meth:`gzip_variant`)."""
        self.path(key)  # validates the key
        return self.root / "gzip" / key[:2] / f"{key}.gz"

    def gzip_variant(self, key: str) -> Path:
        """A gzip-compressed copy of blob ``key``, made (atomically) on first use.

        The compressed bytes are deterministic (no file name, mtime 0), so every server
        process produces the same file for the same blob.
        """
        target = self.gzip_path(key)
        if not target.is_file():
            data = self.read(key)
            self._atomic_write(target, gzip.compress(data, compresslevel=GZIP_LEVEL, mtime=0))
        return target

    def keys(self) -> Iterable[str]:
        """Every blob key on disk (for garbage collection and checks)."""
        if not self.root.is_dir():
            return
        for sub in sorted(self.root.iterdir()):
            if len(sub.name) == 2 and sub.is_dir():
                for f in sorted(sub.iterdir()):
                    if is_blob_key(f.name):
                        yield f.name

    def batch(self) -> BlobBatch:
        """A write batch that can undo its own writes (see :class:`BlobBatch`)."""
        return BlobBatch(self)


class BlobBatch:
    """Writes through a store and remembers which blobs it newly created.

    Used by all-or-nothing operations (dataset import): on failure call :meth:`discard` after the
    database transaction has been rolled back; blobs that existed before the batch are kept.
    """

    def __init__(self, store: BlobStore) -> None:
        self.store = store
        self.created: list[str] = []

    def put(self, data: bytes) -> str:
        key, created = self.store.put(data)
        if created:
            self.created.append(key)
        return key

    def discard(self, keep: Iterable[str] = ()) -> None:
        """Delete the blobs this batch created, except those in ``keep`` (still referenced)."""
        kept = set(keep)
        for key in self.created:
            if key not in kept:
                self.store.delete(key)
        self.created.clear()
