"""The job engine: claims queued runs from the database, executes them on an executor, and
records the outcome.

- Claim: ``queued → running`` with a lease (owner, expiry) in one conditional UPDATE.
- Heartbeat: the engine renews the leases of its in-flight runs every ``lease_s / 3`` and copies
  each worker's progress file into the database.
- Reclaim: a ``running`` run whose lease expired (its server was killed) is queued again, or
  marked done if its result directory was committed before the crash. A run whose worker died
  (broken pool, lost Dask worker, stale worker heartbeat) is queued again, up to ``max_attempts``.
- Complete: only after the worker renamed the finished result directory into place
  (see :mod:`replaybench.campaign.worker`), by a conditional UPDATE on (state, attempt), so a run
  completes exactly once.
- Cancel: queued runs are cancelled in the database; running ones get a cancel marker file that
  the worker's heartbeat thread turns into the pipeline's cancel event."""

from __future__ import annotations

import concurrent.futures as cf
import json
import logging
import os
import secrets
import socket
import threading
import time
from collections.abc import Callable
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path

from sqlalchemy import select

from replaybench.campaign.executors import ExecutorHandle, make_executor
from replaybench.campaign.jobs import campaign_status
from replaybench.campaign.repository import TERMINAL_STATES, Repository, runs
from replaybench.campaign.worker import (
    DEFAULT_RUN_FUNCTION,
    RUN_RECORD,
    RunLayout,
    RunTask,
    execute_run,
    read_metrics,
    read_progress,
)

__all__ = ["EngineConfig", "JobEngine"]

log = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True)
class EngineConfig:
    executor: str = "local"
    workers: int | None = None
    run_function: str = DEFAULT_RUN_FUNCTION
    lease_s: float = 30.0  # a run whose lease is not renewed for this long is retried
    poll_s: float = 0.5
    max_attempts: int = 3
    worker_timeout_s: float = 120.0  # a worker heartbeat older than this counts as a dead worker
    keep_recording: bool = True


@dataclass(slots=True)
class _Inflight:
    future: cf.Future
    attempt: int


class JobEngine:
    """Runs queued runs of ``repo`` with results under ``runs_dir``. Call :meth:`start` for a
    background thread (the server) or :meth:`run_until_done` in the foreground (the CLI)."""

    def __init__(
        self,
        repo: Repository,
        runs_dir: Path,
        config: EngineConfig | None = None,
        executor_factory: Callable[[], ExecutorHandle] | None = None,
    ) -> None:
        self.repo = repo
        self.layout = RunLayout(Path(runs_dir))
        self.cfg = config or EngineConfig()
        self.owner = f"{socket.gethostname()}:{os.getpid()}:{secrets.token_hex(4)}"
        self._factory = executor_factory or (lambda: make_executor(self.cfg.executor, self.cfg.workers))
        self._handle: ExecutorHandle | None = None
        self._inflight: dict[str, _Inflight] = {}
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._last_beat = 0.0
        self.layout.attempts_dir.mkdir(parents=True, exist_ok=True)

    # -- lifecycle ---------------------------------------------------------------------------------
    def start(self) -> None:
        self._thread = threading.Thread(target=self._loop, name="rb-engine", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=10)
        if self._handle is not None:
            self._handle.shutdown(wait=False)
            self._handle = None

    def _loop(self) -> None:
        while not self._stop.is_set():
            try:
                self.step()
            except Exception:  # noqa: BLE001 - the engine thread must survive a bad iteration
                log.exception("job engine step failed; retrying")
            self._stop.wait(self.cfg.poll_s)

    def run_until_done(self, campaign_id: str, on_status: Callable[[dict], None] | None = None) -> dict:
        """Drive the engine in this thread until the campaign is terminal; returns its status."""
        while True:
            self.step()
            status = campaign_status(self.repo, campaign_id, with_runs=False)
            if on_status is not None:
                on_status(status)
            if status["state"] in TERMINAL_STATES and not self._inflight:
                return status
            time.sleep(self.cfg.poll_s)

    @property
    def handle(self) -> ExecutorHandle:
        if self._handle is None:
            self._handle = self._factory()
        return self._handle

    # -- one iteration -----------------------------------------------------------------------------
    def step(self) -> None:
        now = time.time()
        self._reap()
        if now - self._last_beat >= self.cfg.lease_s / 3:
            self._renew_leases(now)
            self._last_beat = now
        self._sync_progress(now)
        self._propagate_cancels()
        self._reclaim_expired(now)
        self._dispatch()

    def _reap(self) -> None:
        for run_id, inf in list(self._inflight.items()):
            if not inf.future.done():
                continue
            del self._inflight[run_id]
            try:
                result = inf.future.result()
            except cf.CancelledError:
                self._finish(run_id, inf.attempt, "cancelled", "cancelled before it started")
                continue
            except BaseException as exc:  # noqa: BLE001 - worker crash, lost worker, broken pool
                self._lost(run_id, inf.attempt, f"{type(exc).__name__}: {exc}")
                if isinstance(exc, BrokenProcessPool) and self._handle is not None:
                    self._handle.shutdown(wait=False)
                    self._handle = None
                continue
            if result["status"] == "done":
                if self.repo.complete_run(run_id, inf.attempt, result["metrics"], result["files"]):
                    self.layout.discard_attempts(run_id)
            else:
                self._finish(run_id, inf.attempt, result["status"], result["error"])

    def _finish(self, run_id: str, attempt: int, state: str, error: str | None) -> None:
        with self.repo.tx(write=True) as c:
            self.repo.set_run(
                c,
                run_id,
                where={"state": "running", "attempt": attempt},
                state=state,
                error=error,
                message=state,
                lease_owner=None,
                lease_expires_at=None,
                finished_at=time.time(),
            )
        self.layout.discard_attempts(run_id)

    def _lost(self, run_id: str, attempt: int, reason: str) -> None:
        log.warning("run %s attempt %d lost: %s", run_id, attempt, reason)
        if self.layout.is_complete(run_id):
            self._complete_from_disk(run_id, attempt)
            return
        if attempt >= self.cfg.max_attempts:
            self._finish(run_id, attempt, "failed", f"gave up after {attempt} attempts; last: {reason}")
            return
        with self.repo.tx(write=True) as c:
            self.repo.set_run(
                c,
                run_id,
                where={"state": "running", "attempt": attempt},
                state="queued",
                message=f"retrying: {reason}"[:300],
                lease_owner=None,
                lease_expires_at=None,
            )

    def _complete_from_disk(self, run_id: str, attempt: int | None) -> bool:
        final = self.layout.final(run_id)
        record = json.loads((final / RUN_RECORD).read_text(encoding="utf-8"))
        metrics = read_metrics(final)
        done = self.repo.complete_run(run_id, attempt, metrics, record.get("files", {}))
        self.layout.discard_attempts(run_id)
        return done

    def _renew_leases(self, now: float) -> None:
        if not self._inflight:
            return
        with self.repo.tx(write=True) as c:
            for run_id in list(self._inflight):
                if not self.repo.set_run(
                    c,
                    run_id,
                    where={"state": "running", "lease_owner": self.owner},
                    lease_expires_at=now + self.cfg.lease_s,
                ):
                    log.warning("run %s: lease taken over by another engine; dropping it", run_id)
                    self._inflight.pop(run_id, None)

    def _sync_progress(self, now: float) -> None:
        updates, dead = [], []
        for run_id, inf in self._inflight.items():
            prog = read_progress(self.layout.progress(run_id, inf.attempt))
            if prog is None:
                continue
            if now - float(prog.get("heartbeat", now)) > self.cfg.worker_timeout_s and not inf.future.done():
                dead.append(run_id)
                continue
            updates.append((run_id, float(prog.get("fraction", 0.0)), str(prog.get("message", ""))[:300]))
        if updates:
            with self.repo.tx(write=True) as c:
                for run_id, fraction, message in updates:
                    self.repo.set_run(
                        c, run_id, where={"state": "running"}, progress=fraction, message=message
                    )
        for run_id in dead:
            inf = self._inflight.pop(run_id)
            inf.future.cancel()
            self._lost(run_id, inf.attempt, "worker heartbeat stopped")

    def _propagate_cancels(self) -> None:
        if not self._inflight:
            return
        with self.repo.tx() as c:
            ids = [
                r.run_id
                for r in c.execute(
                    select(runs.c.run_id).where(
                        runs.c.run_id.in_(list(self._inflight)), runs.c.cancel_requested.is_(True)
                    )
                )
            ]
        for run_id in ids:
            self.layout.cancel_marker(run_id).touch()
            self._inflight[run_id].future.cancel()

    def _reclaim_expired(self, now: float) -> None:
        with self.repo.tx() as c:
            rows = c.execute(
                select(runs.c.run_id, runs.c.attempt, runs.c.cancel_requested).where(
                    runs.c.state == "running", runs.c.lease_expires_at < now
                )
            ).all()
        for run_id, attempt, cancel in rows:
            if run_id in self._inflight:
                continue
            if self.layout.is_complete(run_id):
                self._complete_from_disk(run_id, attempt)
            elif cancel:
                self._finish(run_id, attempt, "cancelled", "cancelled")
            else:
                self._lost(run_id, attempt, "lease expired (server or worker stopped)")

    def _claim(self, run_id: str) -> int | None:
        with self.repo.tx(write=True) as c:
            now = time.time()
            ok = self.repo.set_run(
                c,
                run_id,
                where={"state": "queued"},
                state="running",
                attempt=runs.c.attempt + 1,
                lease_owner=self.owner,
                progress=0.0,
                lease_expires_at=now + self.cfg.lease_s,
                started_at=now,
                message="starting",
            )
            if not ok:
                return None
            return int(c.execute(select(runs.c.attempt).where(runs.c.run_id == run_id)).scalar_one())

    def _dispatch(self) -> None:
        free = self.handle.capacity - len(self._inflight)
        if free <= 0:
            return
        with self.repo.tx() as c:
            rows = c.execute(
                select(runs.c.run_id, runs.c.spec_json)
                .where(runs.c.state == "queued")
                .order_by(runs.c.created_at, runs.c.run_id)
                .limit(free)
            ).all()
        for run_id, spec_json in rows:
            if self.layout.is_complete(run_id):
                self._complete_from_disk(run_id, None)
                continue
            attempt = self._claim(run_id)
            if attempt is None:
                continue
            self.layout.discard_attempts(run_id)
            self.layout.cancel_marker(run_id).unlink(missing_ok=True)
            task = RunTask(
                run_id=run_id,
                attempt=attempt,
                spec_json=spec_json,
                runs_dir=str(self.layout.runs_dir),
                run_function=self.cfg.run_function,
                keep_recording=self.cfg.keep_recording,
            )
            try:
                future = self.handle.executor.submit(execute_run, task)
            except RuntimeError as exc:  # a broken or shut-down pool: recreate it next iteration
                self._handle = None
                self._lost(run_id, attempt, f"could not submit: {exc}")
                continue
            self._inflight[run_id] = _Inflight(future, attempt)
