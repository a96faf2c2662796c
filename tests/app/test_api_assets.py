"""Binary assets: clouds in the WebGL wire layout, gzip, ETag/304 caching, meshes."""

from __future__ import annotations

import gzip
from collections.abc import Callable
from typing import Any

import httpx
import numpy as np

from app.api.assets import accepts_gzip, etag_matches
from app.core import cloud_wire

IDENTITY = {"Accept-Encoding": "identity"}


def _ids(client: Any) -> tuple[int, int, int]:
    obj = client.get("/api/v1/objects").json()["items"][0]
    detail = client.get(f"/api/v1/objects/{obj['id']}").json()
    return obj["id"], detail["parts"][0]["id"], detail["parts"][1]["id"]


def test_part_cloud_decodes_to_the_imported_points(
    client: Any, seed_db: Callable[..., Any]
) -> None:
    ds = seed_db()
    _, part_id, _ = _ids(client)
    r = client.get(f"/api/v1/parts/{part_id}/cloud", headers=IDENTITY)
    assert r.status_code == 200
    assert r.headers["content-type"] == "application/octet-stream"
    assert "content-encoding" not in r.headers
    n = int(r.headers["x-point-count"])
    assert n == 50 and len(r.content) == 15 * n
    points, colors = cloud_wire.decode(r.content)
    expected = ds.clouds["clouds/obj000_p0.ply"]
    np.testing.assert_array_equal(points, expected.points)
    np.testing.assert_array_equal(colors, expected.colors)


def test_object_cloud_and_gzip(client: Any, seed_db: Callable[..., Any]) -> None:
    ds = seed_db()
    object_id, _, _ = _ids(client)
    plain = client.get(f"/api/v1/objects/{object_id}/cloud", headers=IDENTITY)
    zipped = client.get(f"/api/v1/objects/{object_id}/cloud", headers={"Accept-Encoding": "gzip"})
    assert zipped.headers["content-encoding"] == "gzip"
    assert zipped.headers["vary"] == "Accept-Encoding"
    assert zipped.headers["etag"] != plain.headers["etag"]
    assert zipped.content == plain.content  # httpx decodes gzip
    assert int(plain.headers["x-point-count"]) == len(ds.clouds["clouds/obj000.ply"].points)


def test_etag_gives_304_and_immutable_caching(client: Any, seed_db: Callable[..., Any]) -> None:
    seed_db()
    _, part_id, _ = _ids(client)
    url = f"/api/v1/parts/{part_id}/cloud"
    first = client.get(url, headers=IDENTITY)
    etag = first.headers["etag"]
    assert etag.startswith('"') and len(etag) == 66  # the quoted sha256
    assert "immutable" in first.headers["cache-control"]
    again = client.get(url, headers={**IDENTITY, "If-None-Match": f'"other", {etag}'})
    assert again.status_code == 304 and again.content == b""
    assert again.headers["etag"] == etag
    changed = client.get(url, headers={**IDENTITY, "If-None-Match": '"stale"'})
    assert changed.status_code == 200


def test_mesh(client: Any, seed_db: Callable[..., Any]) -> None:
    ds = seed_db()
    _, with_mesh, without_mesh = _ids(client)
    r = client.get(f"/api/v1/parts/{with_mesh}/mesh", headers=IDENTITY)
    assert r.status_code == 200
    assert r.headers["content-type"] == "model/gltf-binary"
    assert r.content == ds.meshes["meshes/obj000_p0.glb"]
    missing = client.get(f"/api/v1/parts/{without_mesh}/mesh")
    assert missing.status_code == 404
    assert missing.headers["content-type"] == "application/problem+json"
    assert "has no mesh" in missing.json()["detail"]


def test_cloud_over_a_real_server(live_server: Any, seed_db: Callable[..., Any]) -> None:
    """A real uvicorn, a real HTTP client, raw gzip bytes on the wire."""
    seed_db()
    with httpx.Client(base_url=live_server.url) as http:
        assert http.get("/healthz").json()["status"] == "ok"
        obj = http.get("/api/v1/objects").json()["items"][0]
        part = http.get(f"/api/v1/objects/{obj['id']}").json()["parts"][0]
        with http.stream("GET", part["cloud_url"], headers={"Accept-Encoding": "gzip"}) as response:
            raw = b"".join(response.iter_raw())
            count = int(response.headers["x-point-count"])
            assert response.headers["content-encoding"] == "gzip"
    points, colors = cloud_wire.decode(gzip.decompress(raw))
    assert len(points) == count == part["point_count"]


def test_header_parsing() -> None:
    assert accepts_gzip("gzip, deflate, br")
    assert accepts_gzip("br;q=1.0, gzip;q=0.5")
    assert accepts_gzip("*")
    assert not accepts_gzip("gzip;q=0")
    assert not accepts_gzip("identity")
    assert not accepts_gzip(None)
    assert etag_matches('W/"abc"', '"abc"')
    assert etag_matches("*", '"abc"')
    assert not etag_matches('"abcd"', '"abc"')
