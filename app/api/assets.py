"""Binary assets: point clouds in the WebGL wire layout and part meshes, straight from blobs.

Clouds (docs/point-cloud-wire.md) are stored at import already in the wire layout, so serving is
a file send. Blobs are immutable and named by their sha256, so each response carries a strong
``ETag`` (the digest; ``-gzip`` appended for the compressed variant) and
``Cache-Control: public, max-age=31536000, immutable``; a matching ``If-None-Match`` gets 304.
With ``Accept-Encoding: gzip`` the cached gzip variant of the blob is sent.
"""

from __future__ import annotations

from pathlib import Path as FilePath
from typing import Any

from fastapi import APIRouter, Request, Response
from fastapi.responses import FileResponse

from app.api.errors import Problem, not_found
from app.api.objects import IdPath
from app.core import cloud_wire
from app.core.blobs import BlobStore
from app.core.deps import BlobsDep, SessionDep
from app.models import Object, Part

router = APIRouter(prefix="/api/v1", tags=["assets"])

CACHE_CONTROL = "public, max-age=31536000, immutable"
GLB_MEDIA_TYPE = "model/gltf-binary"


def accepts_gzip(accept_encoding: str | None) -> bool:
    """True when an ``Accept-Encoding`` header admits gzip (``gzip;q=0`` refuses it)."""
    if not accept_encoding:
        return False
    for item in accept_encoding.split(","):
        token, _, params = item.strip().partition(";")
        if token.strip().lower() not in {"gzip", "*"}:
            continue
        q = 1.0
        for param in params.split(";"):
            name, _, value = param.strip().partition("=")
            if name.strip().lower() == "q":
                try:
                    q = float(value)
                except ValueError:
                    q = 0.0
        return q > 0
    return False


def etag_matches(if_none_match: str | None, etag: str) -> bool:
    """Weak comparison of an ``If-None-Match`` list against ``etag`` (RFC 9110 13.1.2)."""
    if not if_none_match:
        return False
    if if_none_match.strip() == "*":
        return True
    bare = etag.removeprefix("W/")
    return any(tag.strip().removeprefix("W/") == bare for tag in if_none_match.split(","))


def send_blob(
    request: Request,
    blobs: BlobStore,
    key: str,
    *,
    media_type: str,
    headers: dict[str, str] | None = None,
    compressible: bool = True,
) -> Response:
    """A 200 file response (or 304) for blob ``key`` with ETag, caching and optional gzip."""
    gzip = compressible and accepts_gzip(request.headers.get("accept-encoding"))
    etag = f'"{key}-gzip"' if gzip else f'"{key}"'
    common = {"ETag": etag, "Cache-Control": CACHE_CONTROL, **(headers or {})}
    if compressible:
        common["Vary"] = "Accept-Encoding"
    if etag_matches(request.headers.get("if-none-match"), etag):
        return Response(status_code=304, headers=common)
    if not blobs.exists(key):
        raise Problem(503, "The file behind this asset is missing from the blob store.")
    path: FilePath = blobs.gzip_variant(key) if gzip else blobs.path(key)
    if gzip:
        common["Content-Encoding"] = "gzip"
    return FileResponse(path, media_type=media_type, headers=common)


def _cloud(request: Request, blobs: BlobStore, key: str, count: int) -> Response:
    return send_blob(
        request,
        blobs,
        key,
        media_type=cloud_wire.MEDIA_TYPE,
        headers={"X-Point-Count": str(count), "Access-Control-Expose-Headers": "X-Point-Count"},
    )


_CLOUD_DOC: dict[int | str, dict[str, Any]] = {
    200: {
        "content": {"application/octet-stream": {}},
        "description": "n x 3 little-endian float32 positions, then n x 3 uint8 colours.",
    }
}


@router.get("/objects/{object_id}/cloud", responses=_CLOUD_DOC, summary="Scene cloud (binary)")
def object_cloud(
    object_id: IdPath, request: Request, session: SessionDep, blobs: BlobsDep
) -> Response:
    """The object's whole scene cloud, world frame, 15 bytes a point (docs/point-cloud-wire.md)."""
    obj = session.get(Object, object_id)
    if obj is None:
        raise not_found("object", object_id)
    return _cloud(request, blobs, obj.cloud_blob, obj.point_count)


@router.get("/parts/{part_id}/cloud", responses=_CLOUD_DOC, summary="Part cloud (binary)")
def part_cloud(part_id: IdPath, request: Request, session: SessionDep, blobs: BlobsDep) -> Response:
    """The part's points, world frame, 15 bytes a point (docs/point-cloud-wire.md)."""
    part = session.get(Part, part_id)
    if part is None:
        raise not_found("part", part_id)
    return _cloud(request, blobs, part.cloud_blob, part.point_count)


@router.get(
    "/parts/{part_id}/mesh",
    responses={200: {"content": {GLB_MEDIA_TYPE: {}}, "description": "glTF binary, y-up."}},
    summary="Part mesh (glTF binary)",
)
def part_mesh(part_id: IdPath, request: Request, session: SessionDep, blobs: BlobsDep) -> Response:
    """The part's mesh as glTF binary (y-up, as glTF requires); 404 when the part has none."""
    part = session.get(Part, part_id)
    if part is None:
        raise not_found("part", part_id)
    if part.mesh_blob is None:
        raise Problem(404, f"Part {part_id} has no mesh.")
    return send_blob(request, blobs, part.mesh_blob, media_type=GLB_MEDIA_TYPE)
