"""The FastAPI application factory. Nothing is created at import time: ``create_app(settings)``
builds the app, and its lifespan opens the database, creates the storage directories, creates a
first admin token when there is none, and starts the job engine."""

from __future__ import annotations

import logging
from contextlib import asynccontextmanager
from pathlib import Path

from fastapi import FastAPI
from fastapi.staticfiles import StaticFiles
from fastapi.templating import Jinja2Templates

from replaybench import __version__
from replaybench.campaign.engine import EngineConfig, JobEngine
from replaybench.campaign.repository import Repository, tokens
from replaybench.service.auth import create_token
from replaybench.service.problems import BodyLimitMiddleware, install_error_handlers
from replaybench.service.settings import Settings
from replaybench.service.status_cache import StatusCache

__all__ = ["create_app", "API_PREFIX"]

log = logging.getLogger(__name__)
API_PREFIX = "/api/v1"
HERE = Path(__file__).resolve().parent


def _bootstrap_token(settings: Settings, repo: Repository) -> None:
    if not settings.bootstrap_token or repo.select_all(tokens, limit=1):
        return
    _, secret = create_token(repo, "admin", "bootstrap-admin")
    path = settings.storage / "admin-token.txt"
    path.write_text(secret + "\n", encoding="utf-8")
    path.chmod(0o600)
    log.warning("created the first admin token (also in %s): %s — log in at /ui/login", path, secret)


def _engine(settings: Settings, repo: Repository) -> JobEngine:
    cfg = EngineConfig(
        executor=settings.executor,
        workers=settings.workers,
        run_function=settings.run_function,
        lease_s=settings.lease_s,
        max_attempts=settings.max_attempts,
    )
    return JobEngine(repo, settings.runs_dir, cfg)


def _lifespan(settings: Settings):
    @asynccontextmanager
    async def lifespan(app: FastAPI):
        for d in (
            settings.storage,
            settings.runs_dir,
            settings.recordings_dir,
            settings.uploads_dir,
            settings.cache_dir,
        ):
            d.mkdir(parents=True, exist_ok=True)
        repo = Repository(settings.db_url())
        repo.create_schema()
        _bootstrap_token(settings, repo)
        app.state.repo = repo
        app.state.active_uploads = set()
        app.state.token_cache = {}
        app.state.status_cache = StatusCache(repo)
        engine = _engine(settings, repo) if settings.run_engine else None
        app.state.engine = engine
        if engine is not None:
            engine.start()
        try:
            yield
        finally:
            if engine is not None:
                engine.stop()
            repo.dispose()

    return lifespan


def create_app(settings: Settings | None = None) -> FastAPI:
    """Build the service for ``settings`` (default: from the environment)."""
    from replaybench.service.routes import ROUTERS, ui

    settings = settings or Settings()
    app = FastAPI(
        title="replaybench",
        version=__version__,
        lifespan=_lifespan(settings),
        description="GNSS record-and-replay test bench: recordings, campaigns, runs, baselines.",
    )
    app.state.settings = settings
    app.state.templates = Jinja2Templates(directory=str(HERE / "templates"))
    install_error_handlers(app)
    app.add_middleware(
        BodyLimitMiddleware, max_bytes=settings.max_request_bytes, max_chunk_bytes=settings.max_chunk_bytes
    )
    for router in ROUTERS:
        app.include_router(router, prefix=API_PREFIX)
    app.include_router(ui.router)
    app.mount("/static", StaticFiles(directory=str(HERE / "static")), name="static")
    return app
