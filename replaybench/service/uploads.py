"""Recordings: a resumable raw upload protocol and the recording store behind it.

Protocol (a small subset of the tus idea):

1. ``POST /recordings/uploads`` ``{name, size_bytes, sha256?}`` → ``201``, ``Location``, ``Upload-Offset: 0``.
2. ``PATCH /recordings/uploads/{id}`` with ``Upload-Offset: N`` and raw bytes
   (``Content-Type: application/offset+octet-stream``), any number of times; the body is
   streamed to disk, never held in memory. A wrong offset gets ``409`` with the right one.
3. After an interruption, ``HEAD /recordings/uploads/{id}`` returns the ``Upload-Offset`` the
   server has on disk; continue from there.
4. The PATCH that reaches ``size_bytes`` checks the sha256 (when given), opens the file as a
   recording (a file that is not one is rejected, 422) and moves it into the store."""

from __future__ import annotations

import hashlib
import json
import os
import secrets
import shutil
import time
from pathlib import Path

from sqlalchemy import delete, update

from replaybench.campaign.repository import Repository, recordings, uploads
from replaybench.core.errors import ConfigError, NotFoundError, ReplaybenchError
from replaybench.service.settings import Settings

__all__ = [
    "create_upload",
    "upload_offset",
    "part_path",
    "finalize_upload",
    "get_upload",
    "abort_upload",
    "recording_path",
    "get_recording",
    "delete_recording",
    "inspect_file",
]


def part_path(settings: Settings, upload_id: str) -> Path:
    return settings.uploads_dir / f"{upload_id}.part"


def recording_path(settings: Settings, recording_id: str) -> Path:
    return settings.recordings_dir / f"{recording_id}.mcap"


def create_upload(
    settings: Settings, repo: Repository, name: str, size_bytes: int, sha256: str | None
) -> dict:
    if size_bytes > settings.max_upload_bytes:
        raise ConfigError(f"size_bytes {size_bytes} exceeds the limit of {settings.max_upload_bytes} bytes")
    upload_id = secrets.token_hex(8)
    with repo.tx(write=True) as c:
        repo.insert(
            c,
            uploads,
            id=upload_id,
            name=name,
            size_bytes=size_bytes,
            sha256=sha256,
            state="open",
            created_at=time.time(),
        )
    # after the row: a rejected insert leaves no file behind (a missing part file is offset 0)
    settings.uploads_dir.mkdir(parents=True, exist_ok=True)
    part_path(settings, upload_id).touch()
    return get_upload(settings, repo, upload_id)


def get_upload(settings: Settings, repo: Repository, upload_id: str) -> dict:
    row = repo.select_one(uploads, id=upload_id)
    if row is None:
        raise NotFoundError(f"upload {upload_id} does not exist")
    offset = upload_offset(settings, row)
    return {
        "id": row["id"],
        "name": row["name"],
        "size_bytes": row["size_bytes"],
        "offset": offset,
        "state": row["state"],
        "recording_id": row["recording_id"],
        "error": row["error"],
    }


def upload_offset(settings: Settings, row: dict) -> int:
    if row["state"] == "complete":
        return row["size_bytes"]
    try:
        return part_path(settings, row["id"]).stat().st_size
    except FileNotFoundError:
        return 0


def open_upload(repo: Repository, upload_id: str) -> dict:
    row = repo.select_one(uploads, id=upload_id)
    if row is None:
        raise NotFoundError(f"upload {upload_id} does not exist")
    if row["state"] != "open":
        raise ConfigError(f"upload {upload_id} is {row['state']}; start a new upload")
    return row


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(4 * 2**20):
            h.update(chunk)
    return h.hexdigest()


def inspect_file(path: Path) -> dict:
    """What a recording holds (bands, duration, topics, metadata) — raises if it is not one."""
    from replaybench.store.reader import open_recording

    with open_recording(path) as rec:
        bands = {
            b: {
                "sample_rate_hz": i.sample_rate_hz,
                "center_freq_hz": i.center_freq_hz,
                "if_freq_hz": i.if_freq_hz,
                "sample_format": i.sample_format,
                "bits": i.bits,
                "duration_s": rec.duration_s(b),
            }
            for b, i in rec.bands.items()
        }
        meta = {
            k: rec.meta.get(k)
            for k in ("title", "site", "frontend", "start_gps", "start_gps_ns", "provenance")
        }
        return {"bands": bands, "topics": rec.topics(), "meta": meta, "size_bytes": rec.size_bytes}


def _reject(repo: Repository, upload_id: str, path: Path, message: str) -> None:
    path.unlink(missing_ok=True)
    with repo.tx(write=True) as c:
        c.execute(update(uploads).where(uploads.c.id == upload_id).values(state="rejected", error=message))


def finalize_upload(settings: Settings, repo: Repository, row: dict) -> dict:
    """Verify and move a fully received upload into the recording store."""
    path = part_path(settings, row["id"])
    if row["sha256"] and _sha256(path) != row["sha256"].lower():
        _reject(repo, row["id"], path, "sha256 mismatch")
        raise ConfigError(f"upload {row['id']}: the received bytes do not match the declared sha256")
    try:
        info = inspect_file(path)
    except ReplaybenchError as exc:
        message = str(exc).replace(str(path), row["name"])  # never show server paths
        _reject(repo, row["id"], path, message)
        raise ConfigError(f"upload {row['id']} is not a replaybench recording: {message}") from None
    recording_id = row["id"]
    settings.recordings_dir.mkdir(parents=True, exist_ok=True)
    os.replace(path, recording_path(settings, recording_id))
    with repo.tx(write=True) as c:
        repo.insert(
            c,
            recordings,
            id=recording_id,
            name=row["name"],
            size_bytes=row["size_bytes"],
            sha256=row["sha256"],
            info_json=json.dumps(info, default=str),
            created_at=time.time(),
        )
        c.execute(
            update(uploads)
            .where(uploads.c.id == row["id"])
            .values(state="complete", recording_id=recording_id)
        )
    return get_upload(settings, repo, row["id"])


def abort_upload(settings: Settings, repo: Repository, upload_id: str) -> None:
    open_upload(repo, upload_id)
    part_path(settings, upload_id).unlink(missing_ok=True)
    with repo.tx(write=True) as c:
        c.execute(delete(uploads).where(uploads.c.id == upload_id))


def get_recording(repo: Repository, recording_id: str) -> dict:
    row = repo.select_one(recordings, id=recording_id)
    if row is None:
        raise NotFoundError(f"recording {recording_id} does not exist")
    return _recording_view(row)


def list_recordings(repo: Repository) -> list[dict]:
    """Every recording, newest first, in one query."""
    return [_recording_view(row) for row in repo.select_all(recordings)]


def _recording_view(row: dict) -> dict:
    return {
        "id": row["id"],
        "name": row["name"],
        "size_bytes": row["size_bytes"],
        "sha256": row["sha256"],
        "created_at": row["created_at"],
        "info": json.loads(row["info_json"] or "{}"),
    }


def delete_recording(settings: Settings, repo: Repository, recording_id: str) -> None:
    get_recording(repo, recording_id)
    with repo.tx(write=True) as c:
        c.execute(delete(recordings).where(recordings.c.id == recording_id))
    recording_path(settings, recording_id).unlink(missing_ok=True)
    shutil.rmtree(settings.cache_dir / "recordings" / recording_id, ignore_errors=True)
