"""Baselines: a named snapshot of a finished run's metrics, to compare later runs against."""

from __future__ import annotations

import json
import time
from typing import Annotated

from fastapi import APIRouter, Path, Response
from pydantic import BaseModel, ConfigDict, Field
from sqlalchemy import delete
from sqlalchemy.exc import IntegrityError

from replaybench.campaign.repository import Repository, baselines
from replaybench.core.errors import ConfigError, NotFoundError
from replaybench.scoring.compare import compare_metrics
from replaybench.service.deps import AdminUser, Hex16, ReadUser, RepoDep, RunUser, SettingsDep
from replaybench.service.results import done_run

__all__ = ["router"]

router = APIRouter(prefix="/baselines", tags=["baselines"])
Name = Annotated[str, Path(pattern=r"^[A-Za-z0-9_.-]{1,200}$")]


class BaselineIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    name: str = Field(pattern=r"^[A-Za-z0-9_.-]{1,200}$")
    run_id: str = Field(pattern=r"^[0-9a-f]{16}$")
    note: str = Field(default="", max_length=2000)


def _view(row: dict) -> dict:
    return {
        "name": row["name"],
        "run_id": row["run_id"],
        "note": row["note"],
        "created_at": row["created_at"],
        "metrics": json.loads(row["metrics_json"]),
    }


def _get(repo: Repository, name: str) -> dict:
    row = repo.select_one(baselines, name=name)
    if row is None:
        raise NotFoundError(f"baseline {name!r} does not exist")
    return row


@router.get("")
def list_baselines(repo: RepoDep, _: ReadUser) -> list[dict]:
    return [_view(r) for r in repo.select_all(baselines)]


@router.post("", status_code=201)
def create(body: BaselineIn, repo: RepoDep, settings: SettingsDep, _: RunUser) -> dict:
    metrics = done_run(settings, repo, body.run_id)[0]["metrics"]
    try:
        with repo.tx(write=True) as c:
            repo.insert(
                c,
                baselines,
                name=body.name,
                run_id=body.run_id,
                note=body.note,
                metrics_json=json.dumps(metrics),
                created_at=time.time(),
            )
    except IntegrityError:
        raise ConfigError(
            f"baseline {body.name!r} exists already; delete it first or pick another name"
        ) from None
    return _view(_get(repo, body.name))


@router.get("/{name}")
def get_baseline(name: Name, repo: RepoDep, _: ReadUser) -> dict:
    return _view(_get(repo, name))


@router.get("/{name}/compare/{run_id}")
def compare(name: Name, run_id: Hex16, repo: RepoDep, settings: SettingsDep, _: ReadUser) -> dict:
    base = _view(_get(repo, name))
    run = done_run(settings, repo, run_id)[0]
    return {"baseline": name, "run_id": run_id, "metrics": compare_metrics(base["metrics"], run["metrics"])}


@router.delete("/{name}", status_code=204)
def remove(name: Name, repo: RepoDep, _: AdminUser) -> Response:
    _get(repo, name)
    with repo.tx(write=True) as c:
        c.execute(delete(baselines).where(baselines.c.name == name))
    return Response(status_code=204)
