"""Finished runs as the API and the UI see them: a run's files exist only once it is done."""

from __future__ import annotations

import json
from pathlib import Path

from replaybench.campaign.repository import Repository
from replaybench.core.errors import ConfigError, NotFoundError
from replaybench.service.settings import Settings

__all__ = ["RunNotReadyError", "run_view", "done_run", "done_run_dir", "run_file"]

_FILES = {
    "result.mcap": "result_mcap",
    "recording.mcap": "recording_mcap",
    "report.html": "report_html",
    "metrics.json": "metrics_json",
}


class RunNotReadyError(ConfigError):
    """The run has no results yet (queued, running, failed or cancelled)."""

    status_code = 409


def _row(repo: Repository, run_id: str):
    row = repo.get_run(run_id)
    if row is None:
        raise NotFoundError(f"run {run_id} does not exist")
    return row


def run_view(repo: Repository, run_id: str) -> dict:
    return _view(_row(repo, run_id))


def _view(row) -> dict:
    return {
        "run_id": row["run_id"],
        "name": row["name"],
        "state": row["state"],
        "progress": row["progress"],
        "message": row["message"],
        "attempt": row["attempt"],
        "error": row["error"],
        "created_at": row["created_at"],
        "started_at": row["started_at"],
        "finished_at": row["finished_at"],
        "spec": json.loads(row["spec_json"]),
        "metrics": json.loads(row["metrics_json"]) if row["metrics_json"] else None,
        "files": json.loads(row["files_json"]) if row["files_json"] else {},
    }


def done_run(settings: Settings, repo: Repository, run_id: str) -> tuple[dict, Path]:
    """The view and the directory of a finished run, from one lookup."""
    row = _row(repo, run_id)
    if row["state"] != "done":
        raise RunNotReadyError(f"run {run_id} is {row['state']}; its results exist once it is done")
    return _view(row), settings.runs_dir / run_id


def done_run_dir(settings: Settings, repo: Repository, run_id: str) -> Path:
    return done_run(settings, repo, run_id)[1]


def run_file(settings: Settings, repo: Repository, run_id: str, name: str) -> Path:
    """One of result.mcap, recording.mcap, report.html, metrics.json, or plots/<file>."""
    run_dir = done_run_dir(settings, repo, run_id)
    if name.startswith("plots/"):
        path = run_dir / "plots" / Path(name).name
    elif name in _FILES:
        path = run_dir / name
    else:
        raise NotFoundError(f"runs have no file {name!r}")
    if not path.is_file():
        raise NotFoundError(f"run {run_id} has no {name}")
    return path
