"""The campaign status snapshot many pollers share.

``GET /campaigns/{id}`` is what every progress page and script polls. Its JSON body is computed
by one database read (:func:`replaybench.campaign.jobs.campaign_status`) and kept in memory:

- a snapshot taken at repository generation ``g`` is current while the generation is still ``g``:
  every write transaction of this process (the engine's progress copies, a cancel, a submission)
  bumps it, so a client always reads its own writes and the engine's latest progress;
- writers in other processes (a second API process, an engine elsewhere) are not seen by the
  generation, so a snapshot is also refreshed after ``ttl_s``; when only the TTL ran out, callers
  get the previous snapshot while one refresh runs (stale by at most ``ttl_s`` + one read);
- at most one refresh per campaign runs at a time (single flight): 20 pollers arriving together
  after a change wait for the same read instead of each starting one.

All methods run on the event loop; only the database read goes to the thread pool."""

from __future__ import annotations

import asyncio
import json
import time
from dataclasses import dataclass

from fastapi.concurrency import run_in_threadpool

from replaybench.campaign.jobs import campaign_status
from replaybench.campaign.repository import Repository

__all__ = ["StatusCache", "STATUS_TTL_S"]

STATUS_TTL_S = 0.25  # staleness bound for writes made by other processes


@dataclass(slots=True)
class _Snapshot:
    body: bytes
    generation: int
    expires_at: float  # time.monotonic()


@dataclass(slots=True)
class _Refresh:
    generation: int
    task: asyncio.Future


class StatusCache:
    """Per-campaign JSON status bodies of ``repo``; see the module docstring."""

    def __init__(self, repo: Repository, ttl_s: float = STATUS_TTL_S, max_entries: int = 1000) -> None:
        self.repo = repo
        self.ttl_s = ttl_s
        self.max_entries = max_entries
        self._snapshots: dict[str, _Snapshot] = {}
        self._refreshing: dict[str, _Refresh] = {}
        self.reads = 0  # database reads made (for tests and the load bench)

    async def get(self, campaign_id: str) -> bytes:
        """The status body of ``campaign_id``; raises NotFoundError for an unknown campaign."""
        generation = self.repo.generation
        snap = self._snapshots.get(campaign_id)
        if snap is not None and snap.generation == generation and snap.expires_at > time.monotonic():
            return snap.body
        refresh = self._refreshing.get(campaign_id)
        if refresh is None or refresh.generation != generation:
            refresh = _Refresh(generation, asyncio.ensure_future(self._refresh(campaign_id, generation)))
            refresh.task.add_done_callback(_retrieve)
            self._refreshing[campaign_id] = refresh
        if snap is not None and snap.generation == generation:
            return snap.body  # only the TTL ran out: serve it while the refresh runs
        return await asyncio.shield(refresh.task)

    def _read(self, campaign_id: str) -> bytes:
        self.reads += 1
        return json.dumps(campaign_status(self.repo, campaign_id)).encode()

    async def _refresh(self, campaign_id: str, generation: int) -> bytes:
        try:
            body = await run_in_threadpool(self._read, campaign_id)
        finally:
            current = self._refreshing.get(campaign_id)
            if current is not None and current.generation == generation:
                del self._refreshing[campaign_id]
        snap = self._snapshots.get(campaign_id)
        if snap is None or snap.generation <= generation:
            if snap is None and len(self._snapshots) >= self.max_entries:
                self._snapshots.clear()
            self._snapshots[campaign_id] = _Snapshot(body, generation, time.monotonic() + self.ttl_s)
        return body


def _retrieve(task: asyncio.Future) -> None:
    """Mark a refresh's exception as seen (the awaiting requests report it; a refresh that only
    stale readers started must not log 'exception was never retrieved')."""
    if not task.cancelled():
        task.exception()
