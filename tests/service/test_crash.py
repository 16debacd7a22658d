"""kill -9 the server and its worker processes mid-campaign, restart it: the campaign completes,
every run appears exactly once with complete results, and no partial result is ever reported.
On SQLite and on PostgreSQL (a throwaway cluster)."""

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest
from service_helpers import FAKE_RUN, write_scenarios

from replaybench.campaign.repository import Repository

REPLAYBENCH = Path(sys.executable).with_name("replaybench")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _env(tmp_path: Path, port: int, database_url: str) -> dict:
    env = dict(os.environ, REPLAYBENCH_DATABASE_URL=database_url)
    env.update(
        REPLAYBENCH_STORAGE=str(tmp_path / "storage"),
        REPLAYBENCH_RUN_FUNCTION=FAKE_RUN,
        REPLAYBENCH_EXECUTOR="local:2",
        REPLAYBENCH_LEASE_S="2",
        REPLAYBENCH_PORT=str(port),
        REPLAYBENCH_HOST="127.0.0.1",
        REPLAYBENCH_SCENARIOS_DIR=str(tmp_path / "scenarios"),
        REPLAYBENCH_BOOTSTRAP_TOKEN="false",
    )
    return env


def _start(env: dict, port: int, log: Path) -> subprocess.Popen:
    with open(log, "ab") as out:
        proc = subprocess.Popen(
            [str(REPLAYBENCH), "serve"], env=env, start_new_session=True, stdout=out, stderr=subprocess.STDOUT
        )
    t_end = time.monotonic() + 60
    while time.monotonic() < t_end:
        try:
            if httpx.get(f"http://127.0.0.1:{port}/api/v1/health", timeout=1).status_code == 200:
                return proc
        except httpx.HTTPError:
            pass
        if proc.poll() is not None:
            raise AssertionError(f"server exited: {log.read_text()[-2000:]}")
        time.sleep(0.2)
    raise AssertionError("server did not start")


def _check_done_runs_complete(status: dict, runs_dir: Path) -> None:
    for r in status["runs"]:
        if r["state"] == "done":
            final = runs_dir / r["run_id"]
            assert (final / "run.json").is_file() and (final / "metrics.json").is_file(), r
            assert json.loads((final / "metrics.json").read_text()) == r["metrics"]


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
        return True
    except ProcessLookupError:
        return False


@pytest.fixture(params=["sqlite", "postgresql"])
def database_url(request, tmp_path):
    if request.param == "sqlite":
        return f"sqlite:///{tmp_path / 'storage' / 'replaybench.db'}"
    return request.getfixturevalue("pg_url")


@pytest.mark.slow
def test_server_killed_mid_campaign_recovers(tmp_path, database_url):
    write_scenarios(tmp_path / "scenarios", sleep_s=1.5)
    port = _free_port()
    env = _env(tmp_path, port, database_url)
    token = subprocess.run(
        [str(REPLAYBENCH), "token", "create", "--scope", "run", "--name", "crash"],
        env=env,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    h = {"Authorization": f"Bearer {token}"}
    base = f"http://127.0.0.1:{port}/api/v1"
    runs_dir = tmp_path / "storage" / "runs"
    log = tmp_path / "server.log"
    proc = _start(env, port, log)
    try:
        body = {
            "name": "crash",
            "sources": [{"scenario": "open_sky"}],
            "impairments": {"clean": [], "cw": [{"type": "cw", "jn_db": 20}]},
            "receivers": ["scalar", "tc", "utc"],
        }
        cid = httpx.post(f"{base}/campaigns", json=body, headers=h, timeout=10).json()["id"]
        t_end = time.monotonic() + 60
        while time.monotonic() < t_end:
            st = httpx.get(f"{base}/campaigns/{cid}", headers=h, timeout=10).json()
            _check_done_runs_complete(st, runs_dir)
            if st["counts"]["done"] >= 1 and st["counts"]["running"] >= 1:
                break
            time.sleep(0.1)
        assert st["counts"]["done"] < 6, "the campaign finished before the kill"
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
        t_end = time.monotonic() + 10
        while _group_alive(proc.pid) and time.monotonic() < t_end:
            time.sleep(0.1)
        assert not _group_alive(proc.pid), "worker processes survived kill -9"
        proc = _start(env, port, log)
        t_end = time.monotonic() + 90
        while time.monotonic() < t_end:
            st = httpx.get(f"{base}/campaigns/{cid}", headers=h, timeout=10).json()
            _check_done_runs_complete(st, runs_dir)
            if st["state"] in ("done", "failed", "cancelled"):
                break
            time.sleep(0.2)
        assert st["state"] == "done", st
        ids = [r["run_id"] for r in st["runs"]]
        assert len(ids) == 6 and len(set(ids)) == 6
        assert any(r["attempt"] >= 2 for r in st["runs"]), "no run was interrupted and retried"
        for r in st["runs"]:
            metrics = httpx.get(f"{base}/runs/{r['run_id']}/metrics", headers=h, timeout=10).json()
            assert metrics == json.loads((runs_dir / r["run_id"] / "metrics.json").read_text())
        assert sorted(p.name for p in runs_dir.iterdir() if not p.name.startswith(".")) == sorted(ids)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGTERM)
            proc.wait(timeout=20)
    repo = Repository(database_url)
    assert sorted(r["completions"] for r in repo.list_runs()) == [1] * 6
    repo.dispose()
