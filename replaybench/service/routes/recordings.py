"""Recordings: resumable raw upload, list, inspect (with spectrum and histogram), download with
Range, delete. The protocol is described in :mod:`replaybench.service.uploads`."""

from __future__ import annotations

import json
from typing import Annotated

from fastapi import APIRouter, Header, Path, Query, Request, Response
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import FileResponse
from pydantic import BaseModel, ConfigDict, Field

from replaybench.core.errors import ConfigError
from replaybench.service import uploads as svc
from replaybench.service.deps import AdminUser, Hex16, ReadUser, RepoDep, RunUser, SettingsDep
from replaybench.service.plotting import recording_plot
from replaybench.service.problems import problem
from replaybench.service.settings import Settings

__all__ = ["router"]

router = APIRouter(prefix="/recordings", tags=["recordings"])
CHUNK_TYPES = ("application/offset+octet-stream", "application/octet-stream")


class UploadIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    name: str = Field(min_length=1, max_length=300)
    size_bytes: int = Field(gt=0)
    sha256: str | None = Field(default=None, pattern=r"^[0-9a-fA-F]{64}$")


class UploadOut(BaseModel):
    id: str
    name: str
    size_bytes: int
    offset: int
    state: str
    recording_id: str | None = None
    error: str | None = None


def _offset_headers(up: dict) -> dict[str, str]:
    return {
        "Upload-Offset": str(up["offset"]),
        "Upload-Length": str(up["size_bytes"]),
        "Cache-Control": "no-store",
    }


@router.post("/uploads", status_code=201, response_model=UploadOut)
def start_upload(
    body: UploadIn, response: Response, settings: SettingsDep, repo: RepoDep, _: RunUser
) -> dict:
    up = svc.create_upload(settings, repo, body.name, body.size_bytes, body.sha256)
    response.headers.update(_offset_headers(up))
    response.headers["Location"] = f"/api/v1/recordings/uploads/{up['id']}"
    return up


@router.head("/uploads/{upload_id}", status_code=200)
def upload_head(upload_id: Hex16, settings: SettingsDep, repo: RepoDep, _: RunUser) -> Response:
    return Response(status_code=200, headers=_offset_headers(svc.get_upload(settings, repo, upload_id)))


@router.get("/uploads/{upload_id}", response_model=UploadOut)
def upload_status(upload_id: Hex16, settings: SettingsDep, repo: RepoDep, _: RunUser) -> dict:
    return svc.get_upload(settings, repo, upload_id)


async def _append(request: Request, settings: Settings, row: dict, offset: int) -> int:
    path = svc.part_path(settings, row["id"])
    remaining = row["size_bytes"] - offset
    path.touch(exist_ok=True)  # created with the row; recreated if the server died in between
    with open(path, "r+b") as f:
        f.seek(offset)
        async for chunk in request.stream():
            if len(chunk) > remaining:
                f.truncate(offset)
                raise ConfigError(f"the chunk goes past the declared size_bytes {row['size_bytes']}")
            f.write(chunk)
            offset += len(chunk)
            remaining -= len(chunk)
        f.flush()
    return offset


@router.patch(
    "/uploads/{upload_id}",
    response_model=UploadOut,
    responses={409: {"description": "Upload-Offset does not match the bytes on the server"}},
)
async def upload_chunk(
    request: Request,
    upload_id: Hex16,
    upload_offset: Annotated[int, Header(ge=0, alias="Upload-Offset")],
    content_type: Annotated[str, Header(alias="Content-Type")],
    settings: SettingsDep,
    repo: RepoDep,
    _: RunUser,
):
    if content_type.split(";")[0].strip().lower() not in CHUNK_TYPES:
        return problem(415, f"upload chunks must be sent as {CHUNK_TYPES[0]}")
    row = await run_in_threadpool(svc.open_upload, repo, upload_id)
    have = svc.upload_offset(settings, row)
    if upload_offset != have:
        return problem(
            409,
            f"Upload-Offset {upload_offset} does not match: the server has {have} bytes",
            headers={"Upload-Offset": str(have)},
            offset=have,
        )
    active = request.app.state.active_uploads
    if upload_id in active:
        return problem(
            409, "another PATCH for this upload is in progress", headers={"Upload-Offset": str(have)}
        )
    active.add(upload_id)
    try:
        offset = await _append(request, settings, row, have)
    finally:
        active.discard(upload_id)
    if offset == row["size_bytes"]:
        up = await run_in_threadpool(svc.finalize_upload, settings, repo, row)
    else:
        up = await run_in_threadpool(svc.get_upload, settings, repo, upload_id)
    return Response(json.dumps(up), media_type="application/json", headers=_offset_headers(up))


@router.delete("/uploads/{upload_id}", status_code=204)
def upload_abort(upload_id: Hex16, settings: SettingsDep, repo: RepoDep, _: RunUser) -> Response:
    svc.abort_upload(settings, repo, upload_id)
    return Response(status_code=204)


@router.get("")
def list_recordings(repo: RepoDep, _: ReadUser) -> list[dict]:
    return svc.list_recordings(repo)


@router.get("/{recording_id}")
def inspect(recording_id: Hex16, repo: RepoDep, _: ReadUser) -> dict:
    return svc.get_recording(repo, recording_id)


@router.get(
    "/{recording_id}/file",
    response_class=FileResponse,
    responses={206: {"description": "partial content (Range)"}, 416: {"description": "bad Range"}},
)
def download(recording_id: Hex16, settings: SettingsDep, repo: RepoDep, _: ReadUser) -> FileResponse:
    rec = svc.get_recording(repo, recording_id)
    return FileResponse(
        svc.recording_path(settings, recording_id),
        media_type="application/octet-stream",
        filename=f"{rec['name'].removesuffix('.mcap')}.mcap",
    )


@router.get("/{recording_id}/plots/{kind}.svg", response_class=FileResponse)
def plot(
    recording_id: Hex16,
    kind: Annotated[str, Path(pattern=r"^(spectrum|histogram)$")],
    settings: SettingsDep,
    repo: RepoDep,
    _: ReadUser,
    band: Annotated[str | None, Query(max_length=16)] = None,
) -> FileResponse:
    svc.get_recording(repo, recording_id)
    path = recording_plot(
        svc.recording_path(settings, recording_id), recording_id, settings.cache_dir, kind, band
    )
    return FileResponse(path, media_type="image/svg+xml")


@router.delete("/{recording_id}", status_code=204)
def delete(recording_id: Hex16, settings: SettingsDep, repo: RepoDep, _: AdminUser) -> Response:
    svc.delete_recording(settings, repo, recording_id)
    return Response(status_code=204)
