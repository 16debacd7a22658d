"""Campaign operations on the repository: submit (idempotent), status, cancel.

Submitting links the planned runs to a new campaign; a run that exists already (same id, from
an earlier submission or another campaign) is reused as it is — finished runs are not redone,
cancelled or failed ones are queued again."""

from __future__ import annotations

import hashlib
import json
import secrets
import time
from collections.abc import Sequence
from dataclasses import dataclass

from sqlalchemy import select
from sqlalchemy.exc import IntegrityError

from replaybench.campaign.planner import PlannedRun
from replaybench.campaign.repository import (
    RUN_STATES,
    TERMINAL_STATES,
    Repository,
    campaign_runs,
    campaigns,
    runs,
)
from replaybench.campaign.spec import CampaignSpec
from replaybench.core.errors import ConfigError, NotFoundError

__all__ = [
    "Submission",
    "IdempotencyConflictError",
    "submit_campaign",
    "campaign_status",
    "cancel_campaign",
    "campaign_state",
    "request_hash",
]


class IdempotencyConflictError(ConfigError):
    """The Idempotency-Key was used before with a different campaign."""


@dataclass(frozen=True, slots=True)
class Submission:
    campaign_id: str
    created: bool  # False when an Idempotency-Key replay returned the earlier campaign
    n_runs: int
    n_reused: int  # runs already done before this submission


def request_hash(spec: CampaignSpec) -> str:
    return hashlib.sha256(json.dumps(spec.model_dump(mode="json"), sort_keys=True).encode()).hexdigest()


def _upsert_runs(repo: Repository, c, planned: Sequence[PlannedRun], now: float) -> int:
    reused = 0
    ids = [p.run_id for p in planned]
    existing = {
        r.run_id: r.state
        for r in c.execute(select(runs.c.run_id, runs.c.state).where(runs.c.run_id.in_(ids)))
    }
    for p in planned:
        state = existing.get(p.run_id)
        if state is None:
            repo.insert(
                c,
                runs,
                run_id=p.run_id,
                name=p.spec.name,
                spec_json=p.spec.model_dump_json(),
                state="queued",
                attempt=0,
                progress=0.0,
                message="queued",
                cancel_requested=False,
                completions=0,
                created_at=now,
            )
        elif state in ("failed", "cancelled"):
            repo.set_run(
                c,
                p.run_id,
                where={"state": state},
                state="queued",
                progress=0.0,
                message="queued",
                error=None,
                cancel_requested=False,
                attempt=0,
            )
        elif state == "done":
            reused += 1
    return reused


def submit_campaign(
    repo: Repository,
    spec: CampaignSpec,
    planned: Sequence[PlannedRun],
    idempotency_key: str | None = None,
    created_by: str | None = None,
) -> Submission:
    """Record a campaign and its runs (one transaction); replays of an Idempotency-Key return
    the first campaign, a key reused with a different spec raises :class:`IdempotencyConflictError`."""
    digest = request_hash(spec)
    if idempotency_key is not None:
        prior = repo.campaign_by_key(idempotency_key)
        if prior is not None:
            return _replay(repo, prior, digest)
    campaign_id = secrets.token_hex(8)
    now = time.time()
    try:
        with repo.tx(write=True) as c:
            reused = _upsert_runs(repo, c, planned, now)
            repo.insert(
                c,
                campaigns,
                id=campaign_id,
                name=spec.name,
                spec_json=spec.model_dump_json(),
                idempotency_key=idempotency_key,
                request_hash=digest,
                cancelled=False,
                created_at=now,
                created_by=created_by,
            )
            for k, p in enumerate(planned):
                repo.insert(
                    c,
                    campaign_runs,
                    campaign_id=campaign_id,
                    run_id=p.run_id,
                    key=p.key,
                    position=k,
                    axes_json=json.dumps(p.axes),
                )
    except IntegrityError:
        prior = repo.campaign_by_key(idempotency_key) if idempotency_key else None
        if prior is None:
            raise
        return _replay(repo, prior, digest)
    return Submission(campaign_id, True, len(planned), reused)


def _replay(repo: Repository, prior: dict, digest: str) -> Submission:
    if prior["request_hash"] != digest:
        raise IdempotencyConflictError(
            "this Idempotency-Key was already used for a different campaign; use a new key for a new campaign"
        )
    n = len(repo.campaign_runs(prior["id"]))
    return Submission(prior["id"], False, n, 0)


def campaign_state(cancelled: bool, counts: dict[str, int]) -> str:
    n = sum(counts.values())
    if counts["running"]:
        return "running"
    if counts["done"] == n:
        return "done"
    if counts["queued"] == 0:
        return "cancelled" if cancelled or counts["failed"] == 0 else "failed"
    if cancelled:
        return "cancelled"
    return "running" if counts["done"] or counts["failed"] else "queued"


def campaign_status(repo: Repository, campaign_id: str, with_runs: bool = True) -> dict:
    """State, progress fraction, counts per state and (optionally) every run's state, all read
    in one transaction (the counts always agree with the runs)."""
    with repo.tx() as c:
        row = repo.get_campaign(campaign_id, c)
        if row is None:
            raise NotFoundError(f"campaign {campaign_id} does not exist")
        if with_runs:
            members = repo.campaign_runs(campaign_id, c)
            counts, progress_sum = _counts(members)
        else:
            counts, progress_sum = repo.campaign_counts(campaign_id, c)
    n = sum(counts.values())
    out = {
        "id": row["id"],
        "name": row["name"],
        "state": campaign_state(row["cancelled"], counts),
        "progress": round(progress_sum / n, 4) if n else 1.0,
        "n_runs": n,
        "counts": counts,
        "created_at": row["created_at"],
        "cancelled": row["cancelled"],
    }
    if with_runs:
        out["runs"] = [_run_status(r) for r in members]
    return out


def _counts(members: Sequence[dict]) -> tuple[dict[str, int], float]:
    """Run counts per state and summed progress (a terminal run counts as 1), as
    :meth:`Repository.campaign_counts` computes them in SQL."""
    counts = {s: 0 for s in RUN_STATES}
    progress = 0.0
    for r in members:
        counts[r["state"]] += 1
        progress += 1.0 if r["state"] in TERMINAL_STATES else float(r["progress"] or 0.0)
    return counts, progress


def _run_status(r: dict) -> dict:
    return {
        "run_id": r["run_id"],
        "key": r["key"],
        "axes": json.loads(r["axes_json"]),
        "state": r["state"],
        "progress": r["progress"],
        "message": r["message"],
        "attempt": r["attempt"],
        "error": r["error"],
        "metrics": json.loads(r["metrics_json"]) if r["metrics_json"] else None,
    }


def cancel_campaign(repo: Repository, campaign_id: str) -> dict:
    """Queued runs stop at once; running runs are asked to stop (the engine signals the worker).
    A run shared with another active campaign keeps going for that campaign."""
    if repo.get_campaign(campaign_id) is None:
        raise NotFoundError(f"campaign {campaign_id} does not exist")
    with repo.tx(write=True) as c:
        c.execute(campaigns.update().where(campaigns.c.id == campaign_id).values(cancelled=True))
        mine = [
            r.run_id
            for r in c.execute(
                select(campaign_runs.c.run_id).where(campaign_runs.c.campaign_id == campaign_id)
            )
        ]
        shared = {
            r.run_id
            for r in c.execute(
                select(campaign_runs.c.run_id)
                .join(campaigns, campaigns.c.id == campaign_runs.c.campaign_id)
                .where(
                    campaign_runs.c.run_id.in_(mine),
                    campaigns.c.id != campaign_id,
                    campaigns.c.cancelled.is_(False),
                )
            )
        }
        for run_id in mine:
            if run_id in shared:
                continue
            if not repo.set_run(
                c,
                run_id,
                where={"state": "queued"},
                state="cancelled",
                message="cancelled",
                finished_at=time.time(),
            ):
                repo.set_run(
                    c, run_id, where={"state": "running"}, cancel_requested=True, message="cancelling"
                )
    return campaign_status(repo, campaign_id, with_runs=False)
