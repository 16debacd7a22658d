"""Runs: status, metrics, plots, HTML report, result MCAP (with Range), comparison of two runs."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Path, Query
from fastapi.responses import FileResponse

from replaybench.scoring.compare import compare_metrics
from replaybench.service.deps import Hex16, Hex16Query, ReadUser, RepoDep, SettingsDep
from replaybench.service.plotting import RUN_PLOTS, available_plots, overlay_cdf, run_plot
from replaybench.service.results import done_run, done_run_dir, run_file, run_view

__all__ = ["router"]

router = APIRouter(prefix="/runs", tags=["runs"])
MCAP = "application/octet-stream"


@router.get("")
def list_runs(
    repo: RepoDep,
    _: ReadUser,
    state: Annotated[str | None, Query(pattern=r"^(queued|running|done|failed|cancelled)$")] = None,
) -> list[dict]:
    return [
        {k: r[k] for k in ("run_id", "name", "state", "progress", "created_at")}
        for r in repo.list_runs(state)
    ]


@router.get("/compare")
def compare(a: Hex16Query, b: Hex16Query, repo: RepoDep, settings: SettingsDep, _: ReadUser) -> dict:
    (ma, _), (mb, _) = (done_run(settings, repo, x) for x in (a, b))
    return {"a": a, "b": b, "metrics": compare_metrics(ma["metrics"], mb["metrics"])}


@router.get("/compare/hpe_cdf.svg", response_class=FileResponse)
def compare_cdf(
    a: Hex16Query, b: Hex16Query, repo: RepoDep, settings: SettingsDep, _: ReadUser
) -> FileResponse:
    runs = [(tag, *done_run(settings, repo, x)) for tag, x in (("a", a), ("b", b))]
    dirs = [(f"{tag}: {view['name']}", run_dir) for tag, view, run_dir in runs]
    return FileResponse(overlay_cdf(dirs, settings.cache_dir), media_type="image/svg+xml")


@router.get("/{run_id}")
def get_run(run_id: Hex16, repo: RepoDep, _: ReadUser) -> dict:
    return run_view(repo, run_id)


@router.get("/{run_id}/metrics")
def metrics(run_id: Hex16, repo: RepoDep, settings: SettingsDep, _: ReadUser) -> dict:
    return done_run(settings, repo, run_id)[0]["metrics"]


@router.get("/{run_id}/plots")
def plots(run_id: Hex16, repo: RepoDep, settings: SettingsDep, _: ReadUser) -> dict:
    run_dir = done_run_dir(settings, repo, run_id)
    rendered = [f"{n}.svg" for n in available_plots(run_dir)]
    pipeline = (
        sorted(p.name for p in (run_dir / "plots").glob("*") if p.is_file())
        if (run_dir / "plots").is_dir()
        else []
    )
    return {"plots": rendered, "pipeline_plots": pipeline}


@router.get("/{run_id}/plots/{name}", response_class=FileResponse)
def plot(
    run_id: Hex16,
    name: Annotated[str, Path(pattern=r"^[A-Za-z0-9_.-]{1,100}$")],
    repo: RepoDep,
    settings: SettingsDep,
    _: ReadUser,
) -> FileResponse:
    stem = name.removesuffix(".svg")
    if stem in RUN_PLOTS and name.endswith(".svg"):
        run_dir = done_run_dir(settings, repo, run_id)
        return FileResponse(run_plot(run_dir, settings.cache_dir, stem), media_type="image/svg+xml")
    return FileResponse(run_file(settings, repo, run_id, f"plots/{name}"))


@router.get("/{run_id}/report", response_class=FileResponse)
def report(run_id: Hex16, repo: RepoDep, settings: SettingsDep, _: ReadUser) -> FileResponse:
    return FileResponse(run_file(settings, repo, run_id, "report.html"), media_type="text/html")


@router.get(
    "/{run_id}/result.mcap",
    response_class=FileResponse,
    responses={206: {"description": "partial content (Range)"}},
)
def result_mcap(run_id: Hex16, repo: RepoDep, settings: SettingsDep, _: ReadUser) -> FileResponse:
    return FileResponse(
        run_file(settings, repo, run_id, "result.mcap"), media_type=MCAP, filename=f"{run_id}-result.mcap"
    )


@router.get(
    "/{run_id}/recording.mcap",
    response_class=FileResponse,
    responses={206: {"description": "partial content (Range)"}},
)
def recording_mcap(run_id: Hex16, repo: RepoDep, settings: SettingsDep, _: ReadUser) -> FileResponse:
    return FileResponse(
        run_file(settings, repo, run_id, "recording.mcap"),
        media_type=MCAP,
        filename=f"{run_id}-recording.mcap",
    )
