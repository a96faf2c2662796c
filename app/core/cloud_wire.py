"""The compact point-cloud wire format the browser uploads straight into WebGL buffers.

Layout (docs/point-cloud-wire.md), for ``n`` points, 15 bytes a point::

    bytes [0, 12n)     positions: n x (x, y, z) little-endian float32, metres, world frame (z up)
    bytes [12n, 15n)   colours:   n x (r, g, b) uint8

No header: the point count travels in the ``X-Point-Count`` HTTP header and equals
``len(body) // 15``. Positions first and colours second so that the client makes two typed-array
views (``Float32Array(buf, 0, 3n)``, ``Uint8Array(buf, 12n, 3n)``) without copying.
"""

from __future__ import annotations

import numpy as np

BYTES_PER_POINT = 15
MEDIA_TYPE = "application/octet-stream"


def encode(points: np.ndarray, colors: np.ndarray) -> bytes:
    """Wire bytes of ``points (n, 3)`` (cast to float32) and ``colors (n, 3) uint8``."""
    pts = np.asarray(points)
    cols = np.asarray(colors)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points must have shape (n, 3), got {pts.shape}")
    if cols.shape != pts.shape:
        raise ValueError(f"colors must have shape {pts.shape}, got {cols.shape}")
    if cols.dtype != np.uint8:
        raise ValueError(f"colors must be uint8, got {cols.dtype}")
    pts32 = np.ascontiguousarray(pts, dtype="<f4")
    if not np.isfinite(pts32).all():
        raise ValueError("points contain NaN or infinite coordinates")
    return pts32.tobytes() + np.ascontiguousarray(cols).tobytes()


def point_count(data: bytes) -> int:
    """The number of points in wire bytes; ValueError when the length is not a multiple of 15."""
    if len(data) % BYTES_PER_POINT:
        raise ValueError(f"wire cloud of {len(data)} bytes is not a multiple of {BYTES_PER_POINT}")
    return len(data) // BYTES_PER_POINT


def decode(data: bytes) -> tuple[np.ndarray, np.ndarray]:
    """``(points (n, 3) float32, colors (n, 3) uint8)`` from wire bytes (copies, writable)."""
    n = point_count(data)
    points = np.frombuffer(data, dtype="<f4", count=3 * n).reshape(n, 3).astype(np.float32)
    colors = np.frombuffer(data, dtype=np.uint8, offset=12 * n).reshape(n, 3).copy()
    return points, colors
