"""The repository on both databases (``repo`` runs on SQLite and on PostgreSQL): concurrent
submissions, two engines racing for the same runs, column types, the write generation."""

import threading
import time

import pytest
from campaign_helpers import FAKE_RUN, small_campaign

from replaybench.campaign.engine import EngineConfig, JobEngine
from replaybench.campaign.jobs import campaign_status, submit_campaign
from replaybench.campaign.planner import plan_campaign
from replaybench.campaign.repository import Repository, campaign_runs, recordings, runs, uploads
from replaybench.campaign.spec import campaign_from_mapping


def _together(n, fn):
    """Call ``fn(k)`` in ``n`` threads released at the same instant; returns results or raises."""
    barrier = threading.Barrier(n)
    results, errors = [None] * n, []

    def work(k):
        barrier.wait()
        try:
            results[k] = fn(k)
        except Exception as exc:  # noqa: BLE001 - collected and re-raised below
            errors.append(exc)

    threads = [threading.Thread(target=work, args=(k,)) for k in range(n)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    if errors:
        raise errors[0]
    return results


def test_concurrent_submissions_of_one_campaign_share_its_runs(repo):
    """Eight clients submit the same campaign (no Idempotency-Key) at the same time: eight
    campaigns, but each run exists once (no duplicate-key error from a check-then-insert race)."""
    spec = campaign_from_mapping(small_campaign())
    planned = plan_campaign(spec)
    subs = _together(8, lambda k: submit_campaign(repo, spec, planned))
    assert len({s.campaign_id for s in subs}) == 8 and all(s.n_runs == 8 for s in subs)
    with repo.tx() as c:
        assert c.execute(runs.select()).all().__len__() == 8
        assert len(c.execute(campaign_runs.select()).all()) == 64


def test_concurrent_replays_of_one_idempotency_key_make_one_campaign(repo):
    spec = campaign_from_mapping(small_campaign())
    planned = plan_campaign(spec)
    subs = _together(6, lambda k: submit_campaign(repo, spec, planned, idempotency_key="same-key"))
    assert len({s.campaign_id for s in subs}) == 1
    assert sum(s.created for s in subs) == 1


def test_two_engines_claim_each_run_once(repo, tmp_path):
    """Two engines (two servers on one database) race for the queued runs: every run is claimed
    once (attempt 1) and completes once."""
    spec = campaign_from_mapping(small_campaign(n_sources=3, sleep_s=0.05))
    planned = plan_campaign(spec)
    sub = submit_campaign(repo, spec, planned)
    cfg = EngineConfig(executor="thread:4", run_function=FAKE_RUN, poll_s=0.02)
    engines = [JobEngine(repo, tmp_path / "runs", cfg) for _ in range(2)]
    try:
        t_end = time.monotonic() + 30
        while campaign_status(repo, sub.campaign_id, with_runs=False)["state"] != "done":
            assert time.monotonic() < t_end, campaign_status(repo, sub.campaign_id, with_runs=False)
            _together(2, lambda k: engines[k].step())
    finally:
        for e in engines:
            e.stop()
    rows = [repo.get_run(p.run_id) for p in planned]
    assert [(r["state"], r["attempt"], r["completions"]) for r in rows] == [("done", 1, 1)] * len(planned)


def test_sizes_beyond_32_bits_round_trip(repo):
    """A 200 GiB recording's size (the upload limit's default) is stored exactly on both databases."""
    size = 200 * 2**30
    with repo.tx(write=True) as c:
        repo.insert(c, recordings, id="a" * 16, name="big.mcap", size_bytes=size, created_at=1.0)
        repo.insert(c, uploads, id="u" * 16, name="big.mcap", size_bytes=size, state="open", created_at=1.0)
    assert repo.select_one(recordings, id="a" * 16)["size_bytes"] == size
    assert repo.select_one(uploads, id="u" * 16)["size_bytes"] == size


def test_generation_moves_on_every_committed_write_only(repo):
    g0 = repo.generation
    repo.list_runs()
    assert repo.generation == g0
    with repo.tx(write=True) as c:
        repo.insert(c, recordings, id="b" * 16, name="r", size_bytes=1, created_at=1.0)
    g1 = repo.generation
    assert g1 != g0
    with pytest.raises(RuntimeError), repo.tx(write=True) as c:
        repo.insert(c, recordings, id="c" * 16, name="r", size_bytes=1, created_at=1.0)
        raise RuntimeError("rolled back")
    assert repo.generation == g1 and repo.select_one(recordings, id="c" * 16) is None


def test_database_url_errors_name_the_url():
    from replaybench.core.errors import ConfigError

    with pytest.raises(ConfigError, match="nosuchdriver"):
        Repository("nosuchdriver://x/y")
