"""Campaigns: submit (``Idempotency-Key``), list, status, server-sent progress events, cancel,
and the HPE CDF of all its runs overlaid."""

from __future__ import annotations

import asyncio
import json
import time
from typing import Annotated

from fastapi import APIRouter, Header, Request, Response
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import FileResponse, StreamingResponse

from replaybench.campaign.jobs import campaign_status, cancel_campaign
from replaybench.campaign.repository import TERMINAL_STATES
from replaybench.campaign.spec import CampaignSpec
from replaybench.service.campaigns import submit
from replaybench.service.deps import Hex16, ReadUser, RepoDep, RunUser, SettingsDep
from replaybench.service.plotting import overlay_cdf

__all__ = ["router"]

router = APIRouter(prefix="/campaigns", tags=["campaigns"])
IdempotencyKey = Annotated[str | None, Header(alias="Idempotency-Key", min_length=1, max_length=200)]
SSE_MAX_S = 3600.0  # a progress stream ends after this long; clients reconnect


@router.post(
    "",
    status_code=201,
    responses={
        200: {"description": "replay of an earlier Idempotency-Key"},
        422: {"description": "invalid campaign, or a reused key"},
    },
)
def submit_campaign(
    spec: CampaignSpec,
    response: Response,
    settings: SettingsDep,
    repo: RepoDep,
    principal: RunUser,
    idempotency_key: IdempotencyKey = None,
) -> dict:
    sub = submit(settings, repo, spec, idempotency_key, principal.name)
    if not sub.created:
        response.status_code = 200
    response.headers["Location"] = f"/api/v1/campaigns/{sub.campaign_id}"
    return {"id": sub.campaign_id, "created": sub.created, "n_runs": sub.n_runs, "n_reused": sub.n_reused}


@router.get("")
def list_campaigns(repo: RepoDep, _: ReadUser) -> list[dict]:
    return [campaign_status(repo, c["id"], with_runs=False) for c in repo.list_campaigns()]


@router.get("/{campaign_id}", response_class=Response, responses={200: {"content": {"application/json": {}}}})
async def status(request: Request, campaign_id: Hex16, _: ReadUser) -> Response:
    """State, progress and every run, from the in-memory snapshot of
    :class:`~replaybench.service.status_cache.StatusCache` (current as of this process's last
    write, at most ``STATUS_TTL_S`` behind other processes), so many pollers cost one read."""
    body = await request.app.state.status_cache.get(campaign_id)
    return Response(body, media_type="application/json")


@router.get(
    "/{campaign_id}/events",
    response_class=StreamingResponse,
    responses={200: {"content": {"text/event-stream": {}}, "description": "progress events"}},
)
async def events(request: Request, campaign_id: Hex16, repo: RepoDep, _: ReadUser) -> StreamingResponse:
    first = await run_in_threadpool(campaign_status, repo, campaign_id, False)

    async def stream():
        last, status, t_end = None, first, time.monotonic() + SSE_MAX_S
        while True:
            text = json.dumps(status, sort_keys=True)
            if text != last:
                yield f"event: progress\ndata: {text}\n\n"
                last = text
            if status["state"] in TERMINAL_STATES:
                yield f"event: done\ndata: {text}\n\n"
                return
            if time.monotonic() > t_end or await request.is_disconnected():
                return
            await asyncio.sleep(0.5)
            status = await run_in_threadpool(campaign_status, repo, campaign_id, False)

    return StreamingResponse(stream(), media_type="text/event-stream", headers={"Cache-Control": "no-store"})


@router.post("/{campaign_id}/cancel")
def cancel(campaign_id: Hex16, repo: RepoDep, _: RunUser) -> dict:
    return cancel_campaign(repo, campaign_id)


@router.get("/{campaign_id}/plots/hpe_cdf.svg", response_class=FileResponse)
def cdf(campaign_id: Hex16, settings: SettingsDep, repo: RepoDep, _: ReadUser) -> FileResponse:
    campaign_status(repo, campaign_id, with_runs=False)
    runs = [
        (r["key"], settings.runs_dir / r["run_id"])
        for r in repo.campaign_runs(campaign_id)
        if r["state"] == "done"
    ]
    return FileResponse(overlay_cdf(runs, settings.cache_dir), media_type="image/svg+xml")
