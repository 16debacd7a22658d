"""The shared campaign status snapshot: one read for many simultaneous pollers, read-your-writes
within the process, a TTL bound for writes of other processes, unknown campaigns not cached."""

import asyncio
import concurrent.futures
import json
import time

import pytest
from campaign_helpers import small_campaign

from replaybench.campaign.jobs import cancel_campaign, submit_campaign
from replaybench.campaign.planner import plan_campaign
from replaybench.campaign.repository import Repository
from replaybench.campaign.spec import campaign_from_mapping
from replaybench.core.errors import NotFoundError
from replaybench.service.status_cache import StatusCache


@pytest.fixture()
def campaign(tmp_path):
    url = f"sqlite:///{tmp_path / 'db.sqlite'}"
    repo = Repository(url)
    repo.create_schema()
    spec = campaign_from_mapping(small_campaign())
    sub = submit_campaign(repo, spec, plan_campaign(spec))
    yield repo, url, sub.campaign_id
    repo.dispose()


def _run(coro):
    """``asyncio.run`` in a thread of its own: the session's sync Playwright keeps an event loop
    running in the main thread."""
    with concurrent.futures.ThreadPoolExecutor(1) as pool:
        return pool.submit(asyncio.run, coro).result()


def _state(body: bytes) -> str:
    return json.loads(body)["state"]


def test_simultaneous_pollers_share_one_read(campaign):
    repo, _, cid = campaign
    cache = StatusCache(repo, ttl_s=60)

    async def poll():
        return await asyncio.gather(*(cache.get(cid) for _ in range(20)))

    bodies = _run(poll())
    assert cache.reads == 1 and len(set(bodies)) == 1 and _state(bodies[0]) == "queued"
    assert json.loads(bodies[0])["n_runs"] == 8


def test_a_write_of_this_process_is_seen_by_the_next_poll(campaign):
    repo, _, cid = campaign
    cache = StatusCache(repo, ttl_s=60)  # long TTL: only the write generation can refresh it

    async def scenario():
        before = await cache.get(cid)
        again = await cache.get(cid)
        await asyncio.to_thread(cancel_campaign, repo, cid)
        after = await cache.get(cid)
        return before, again, after

    before, again, after = _run(scenario())
    assert _state(before) == "queued" and again == before and cache.reads == 2
    assert _state(after) == "cancelled" and json.loads(after)["counts"]["cancelled"] == 8


def test_writes_of_another_process_show_within_the_ttl(campaign):
    repo, url, cid = campaign
    other = Repository(url)  # another server on the same database: its writes bump no generation here
    cache = StatusCache(repo, ttl_s=0.5)

    async def scenario():
        first = await cache.get(cid)
        cancel_campaign(other, cid)
        within_ttl = await cache.get(cid)
        await asyncio.sleep(0.55)
        stale = await cache.get(cid)  # the TTL ran out: the old snapshot while one refresh runs
        t_end = time.monotonic() + 5
        while cache.reads < 2 and time.monotonic() < t_end:
            await asyncio.sleep(0.01)
        return first, within_ttl, stale, await cache.get(cid)

    try:
        first, within_ttl, stale, fresh = _run(scenario())
    finally:
        other.dispose()
    assert first == within_ttl == stale and _state(first) == "queued"
    assert _state(fresh) == "cancelled" and cache.reads == 2


def test_unknown_campaign_is_not_found_and_not_cached(campaign):
    repo, _, _ = campaign
    cache = StatusCache(repo)

    async def scenario():
        for _ in range(2):
            with pytest.raises(NotFoundError):
                await cache.get("0" * 16)

    _run(scenario())
    assert cache.reads == 2
