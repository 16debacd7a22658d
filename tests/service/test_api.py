"""Every API route: happy path, 401/403, problem+json 4xx for client mistakes."""

import hashlib
import json

import pytest
from service_helpers import auth, make_recording, wait_campaign

API = "/api/v1"


def campaign_body(name="api", sources=("open_sky", "urban"), **extra):
    body = {
        "name": name,
        "seed": 1,
        "sources": [{"scenario": s} for s in sources],
        "impairments": {"clean": [], "cw": [{"type": "cw", "jn_db": 20}]},
        "receivers": ["scalar"],
    }
    body.update(extra)
    return body


def upload(client, token, data: bytes, name="rec.mcap", chunk=100_000, sha=True):
    body = {"name": name, "size_bytes": len(data)}
    if sha:
        body["sha256"] = hashlib.sha256(data).hexdigest()
    r = client.post(f"{API}/recordings/uploads", json=body, headers=auth(token))
    assert r.status_code == 201, r.text
    up = r.json()
    url = r.headers["Location"]
    for off in range(0, len(data), chunk):
        r = client.patch(
            url,
            content=data[off : off + chunk],
            headers={
                **auth(token),
                "Upload-Offset": str(off),
                "Content-Type": "application/offset+octet-stream",
            },
        )
        assert r.status_code == 200 or off + chunk >= len(data), r.text
    return up["id"], r


def test_health_needs_no_token(service):
    client, _, settings = service
    r = client.get(f"{API}/health")
    dialect = "postgresql" if settings.database_url else "sqlite"
    assert r.status_code == 200 and r.json()["status"] == "ok" and r.json()["database"] == dialect


@pytest.mark.parametrize(
    "path", ["/tokens/me", "/scenarios", "/recordings", "/campaigns", "/runs", "/baselines"]
)
def test_reads_need_a_valid_token(service, path):
    client, toks, _ = service
    r = client.get(API + path)
    assert r.status_code == 401 and r.headers["content-type"].startswith("application/problem+json")
    assert "token" in r.json()["detail"]
    assert client.get(API + path, headers=auth("rb_wrong")).status_code == 401
    assert client.get(API + path, headers={"Authorization": "Basic abc"}).status_code == 401
    assert client.get(API + path, headers=auth(toks["read"])).status_code == 200


def test_scopes_are_enforced(service):
    client, toks, _ = service
    r = client.post(f"{API}/campaigns", json=campaign_body(), headers=auth(toks["read"]))
    assert r.status_code == 403 and "run" in r.json()["detail"]
    assert client.get(f"{API}/tokens", headers=auth(toks["run"])).status_code == 403
    assert client.post(f"{API}/tokens", json={"scope": "read"}, headers=auth(toks["run"])).status_code == 403


def test_tokens_create_list_revoke(service):
    client, toks, _ = service
    r = client.post(f"{API}/tokens", json={"scope": "read", "name": "ci"}, headers=auth(toks["admin"]))
    assert r.status_code == 201
    new = r.json()
    assert new["token"].startswith("rb_")
    assert client.get(f"{API}/tokens/me", headers=auth(new["token"])).json()["name"] == "ci"
    listed = client.get(f"{API}/tokens", headers=auth(toks["admin"])).json()
    assert all(t["token"] is None for t in listed) and new["id"] in [t["id"] for t in listed]
    assert client.delete(f"{API}/tokens/{new['id']}", headers=auth(toks["admin"])).status_code == 204
    assert client.get(f"{API}/tokens/me", headers=auth(new["token"])).status_code == 401
    assert client.delete(f"{API}/tokens/{new['id']}", headers=auth(toks["admin"])).status_code == 404
    assert (
        client.post(f"{API}/tokens", json={"scope": "root"}, headers=auth(toks["admin"])).status_code == 422
    )


def test_scenarios(service):
    client, toks, _ = service
    names = [s["name"] for s in client.get(f"{API}/scenarios", headers=auth(toks["read"])).json()]
    assert names == ["open_sky", "urban"]
    one = client.get(f"{API}/scenarios/open_sky", headers=auth(toks["read"])).json()
    assert one["scenario"]["title"] == "Open sky (fake)"
    assert client.get(f"{API}/scenarios/nope", headers=auth(toks["read"])).status_code == 404


def test_campaign_lifecycle_idempotency_and_runs(service):
    client, toks, settings = service
    h = {**auth(toks["run"]), "Idempotency-Key": "k-1"}
    r = client.post(f"{API}/campaigns", json=campaign_body(), headers=h)
    assert r.status_code == 201, r.text
    first = r.json()
    assert first["n_runs"] == 4 and first["created"]
    replay = client.post(f"{API}/campaigns", json=campaign_body(), headers=h)
    assert replay.status_code == 200 and replay.json()["id"] == first["id"]
    clash = client.post(f"{API}/campaigns", json=campaign_body(seed=2), headers=h)
    assert clash.status_code == 422 and "Idempotency-Key" in clash.json()["detail"]
    st = wait_campaign(client, toks["read"], first["id"])
    assert st["state"] == "done" and st["counts"]["done"] == 4 and len(st["runs"]) == 4
    again = client.post(f"{API}/campaigns", json=campaign_body(), headers=auth(toks["run"])).json()
    assert again["id"] != first["id"] and again["n_reused"] == 4
    assert wait_campaign(client, toks["read"], again["id"])["state"] == "done"
    listed = client.get(f"{API}/campaigns", headers=auth(toks["read"])).json()
    assert {c["id"] for c in listed} == {first["id"], again["id"]}
    run_id = st["runs"][0]["run_id"]
    other = st["runs"][1]["run_id"]
    hr = auth(toks["read"])
    run = client.get(f"{API}/runs/{run_id}", headers=hr).json()
    assert run["state"] == "done" and run["spec"]["scenario"]["fake_sleep_s"] == 0.1
    metrics = client.get(f"{API}/runs/{run_id}/metrics", headers=hr).json()
    on_disk = json.loads((settings.runs_dir / run_id / "metrics.json").read_text())
    assert metrics == on_disk
    assert client.get(f"{API}/runs/{run_id}/report", headers=hr).text.startswith("<html>")
    mcap = client.get(f"{API}/runs/{run_id}/result.mcap", headers=hr)
    assert mcap.content == (settings.runs_dir / run_id / "result.mcap").read_bytes()
    assert client.get(f"{API}/runs/{run_id}/recording.mcap", headers=hr).status_code == 404
    plots = client.get(f"{API}/runs/{run_id}/plots", headers=hr).json()
    assert plots["plots"] == ["hpe_cdf.svg", "hpe_time.svg", "trajectory.svg", "cn0.svg"]
    assert plots["pipeline_plots"] == ["note.svg"]
    for name in plots["plots"] + plots["pipeline_plots"]:
        p = client.get(f"{API}/runs/{run_id}/plots/{name}", headers=hr)
        assert p.status_code == 200 and b"<svg" in p.content[:400]
    assert client.get(f"{API}/runs/{run_id}/plots/nope.png", headers=hr).status_code == 404
    cmp = client.get(f"{API}/runs/compare", params={"a": run_id, "b": other}, headers=hr).json()
    assert cmp["metrics"]["hpe_p95_m"]["diff"] == pytest.approx(
        cmp["metrics"]["hpe_p95_m"]["b"] - cmp["metrics"]["hpe_p95_m"]["a"]
    )
    cdf = client.get(f"{API}/runs/compare/hpe_cdf.svg", params={"a": run_id, "b": other}, headers=hr)
    assert cdf.status_code == 200 and b"<svg" in cdf.content[:400]
    assert client.get(f"{API}/campaigns/{first['id']}/plots/hpe_cdf.svg", headers=hr).status_code == 200
    assert [r["state"] for r in client.get(f"{API}/runs", params={"state": "done"}, headers=hr).json()] == [
        "done"
    ] * 4
    events = client.get(f"{API}/campaigns/{first['id']}/events", headers=hr)
    assert events.headers["content-type"].startswith("text/event-stream")
    assert "event: done" in events.text and '"state": "done"' in events.text


def test_cancel_stops_queued_and_running_runs(service):
    client, toks, _ = service
    body = campaign_body(name="slow", sources=[], receivers=["scalar", "tc", "utc"])
    body["sources"] = [{"name": "slow", "scenario": {"fake_sleep_s": 3.0}}]
    cid = client.post(f"{API}/campaigns", json=body, headers=auth(toks["run"])).json()["id"]
    r = client.post(f"{API}/campaigns/{cid}/cancel", headers=auth(toks["run"]))
    assert r.status_code == 200
    st = wait_campaign(client, toks["read"], cid)
    assert st["state"] == "cancelled" and st["counts"]["cancelled"] == 6 and st["counts"]["done"] == 0
    run_id = st["runs"][0]["run_id"]
    r = client.get(f"{API}/runs/{run_id}/metrics", headers=auth(toks["read"]))
    assert r.status_code == 409 and "cancelled" in r.json()["detail"]
    assert client.post(f"{API}/campaigns/{'0' * 16}/cancel", headers=auth(toks["run"])).status_code == 404


def test_failed_run_is_reported_not_retried(service):
    client, toks, _ = service
    body = campaign_body(name="bad")
    body["sources"] = [{"name": "bad", "scenario": {"fake_fail": True}}]
    cid = client.post(f"{API}/campaigns", json=body, headers=auth(toks["run"])).json()["id"]
    st = wait_campaign(client, toks["read"], cid)
    assert st["state"] == "failed"
    assert all(r["attempt"] == 1 and "fake_fail" in r["error"] for r in st["runs"])


@pytest.mark.parametrize(
    "body, needle",
    [
        ({"name": "x"}, "sources"),
        ({"name": "x", "sources": [{"scenario": "nope"}]}, "not found"),
        ({"name": "x", "sources": [{"scenario": "../etc/passwd"}]}, "built-in scenario name"),
        ({"name": "x", "sources": [{"recording": "/etc/passwd"}]}, "id of an uploaded recording"),
        ({"name": "x", "sources": [{"recording": "0123456789abcdef"}]}, "does not exist"),
        ({"name": "x", "sources": [{"scenario": "open_sky"}], "receivers": ["warp"]}, "receiver mode"),
        ({"name": "x", "sources": [{"scenario": "open_sky"}], "impairments": {"a": [{"jn_db": 3}]}}, "type"),
        ({"name": "x", "sources": [{"scenario": "open_sky"}], "quantization": [0]}, "bits"),
        ({"name": "x", "sources": [{"scenario": "open_sky"}], "exclude": [{"planet": "mars"}]}, "axes"),
        ({"name": "x", "sources": [{"scenario": "open_sky"}], "bogus": 1}, "bogus"),
    ],
)
def test_bad_campaigns_are_4xx_with_a_message(service, body, needle):
    client, toks, _ = service
    r = client.post(f"{API}/campaigns", json=body, headers=auth(toks["run"]))
    assert 400 <= r.status_code < 500, r.text
    assert r.headers["content-type"].startswith("application/problem+json")
    assert needle in r.text


def test_bad_requests_are_4xx(service):
    client, toks, _ = service
    h = auth(toks["run"])
    assert (
        client.post(
            f"{API}/campaigns", content=b"{not json", headers={**h, "Content-Type": "application/json"}
        ).status_code
        == 422
    )
    assert client.get(f"{API}/campaigns/xyz", headers=h).status_code == 422
    assert client.get(f"{API}/campaigns/{'a' * 16}", headers=h).status_code == 404
    assert client.get(f"{API}/runs/{'a' * 16}", headers=h).status_code == 404
    assert client.get(f"{API}/nowhere", headers=h).status_code == 404
    big = {"name": "x" * 10, "description": "y" * 2_000_000, "sources": [{"scenario": "open_sky"}]}
    r = client.post(f"{API}/campaigns", json=big, headers=h)
    assert r.status_code == 413 and "larger than" in r.json()["detail"]
    assert client.delete(f"{API}/campaigns/{'a' * 16}", headers=h).status_code == 405


def test_values_a_database_may_refuse_are_never_5xx(service):
    """PostgreSQL refuses NUL characters in texts (SQLite stores them): either way a 2xx or a
    422 with a message, never a 500; a refused upload leaves no file behind."""
    client, toks, settings = service
    h = auth(toks["admin"])
    postgres = settings.database_url is not None
    requests = [
        ("/campaigns", {"name": "nul\x00name", "sources": [{"scenario": "open_sky"}]}),
        ("/campaigns", {"name": "ok", "sources": [{"scenario": "open_sky", "name": "s\x00"}]}),
        ("/recordings/uploads", {"name": "a\x00b.mcap", "size_bytes": 10}),
    ]
    for path, body in requests:
        r = client.post(f"{API}{path}", json=body, headers=h)
        if postgres:
            assert r.status_code == 422 and "cannot be stored" in r.json()["detail"], (path, r.text)
        else:
            assert r.status_code == 201, (path, r.text)
    r = client.post(f"{API}/tokens", json={"scope": "read", "name": "a\x00b"}, headers=h)
    assert r.status_code == 422 and "without NUL" in r.json()["detail"]  # checked before any database
    parts = sorted(p.name for p in settings.uploads_dir.iterdir())
    assert len(parts) == (0 if postgres else 1)
    size = 100 * 2**30  # beyond PostgreSQL's 32-bit INTEGER
    r = client.post(f"{API}/recordings/uploads", json={"name": "big.mcap", "size_bytes": size}, headers=h)
    assert r.status_code == 201, r.text
    assert client.get(r.headers["Location"], headers=h).json()["size_bytes"] == size


def test_upload_inspect_plots_download_range_delete(service, tmp_path):
    client, toks, settings = service
    data = make_recording(tmp_path / "r.mcap").read_bytes()
    rec_id, r = upload(client, toks["run"], data)
    assert r.json()["state"] == "complete" and r.headers["Upload-Offset"] == str(len(data))
    hr = auth(toks["read"])
    info = client.get(f"{API}/recordings/{rec_id}", headers=hr).json()
    assert info["info"]["bands"]["L1"]["duration_s"] == pytest.approx(0.2)
    assert [x["id"] for x in client.get(f"{API}/recordings", headers=hr).json()] == [rec_id]
    for kind in ("spectrum", "histogram"):
        p = client.get(f"{API}/recordings/{rec_id}/plots/{kind}.svg", headers=hr)
        assert p.status_code == 200 and b"<svg" in p.content[:400]
    assert (
        client.get(
            f"{API}/recordings/{rec_id}/plots/spectrum.svg", params={"band": "L5"}, headers=hr
        ).status_code
        == 404
    )
    full = client.get(f"{API}/recordings/{rec_id}/file", headers=hr)
    assert full.content == data
    part = client.get(f"{API}/recordings/{rec_id}/file", headers={**hr, "Range": "bytes=100-1099"})
    assert part.status_code == 206 and part.content == data[100:1100]
    assert part.headers["content-range"] == f"bytes 100-1099/{len(data)}"
    tail = client.get(f"{API}/recordings/{rec_id}/file", headers={**hr, "Range": "bytes=-10"})
    assert tail.status_code == 206 and tail.content == data[-10:]
    bad = client.get(f"{API}/recordings/{rec_id}/file", headers={**hr, "Range": f"bytes={len(data) + 5}-"})
    assert bad.status_code == 416
    assert client.delete(f"{API}/recordings/{rec_id}", headers=auth(toks["run"])).status_code == 403
    assert client.delete(f"{API}/recordings/{rec_id}", headers=auth(toks["admin"])).status_code == 204
    assert client.get(f"{API}/recordings/{rec_id}", headers=hr).status_code == 404
    assert not (settings.recordings_dir / f"{rec_id}.mcap").exists()


def test_resumable_upload_after_interruption_is_byte_identical(service, tmp_path):
    client, toks, settings = service
    data = make_recording(tmp_path / "r.mcap", seed=5).read_bytes()
    h = auth(toks["run"])
    up = client.post(
        f"{API}/recordings/uploads",
        json={"name": "drive.mcap", "size_bytes": len(data), "sha256": hashlib.sha256(data).hexdigest()},
        headers=h,
    ).json()
    url = f"{API}/recordings/uploads/{up['id']}"
    chunk_h = {**h, "Content-Type": "application/offset+octet-stream"}
    assert (
        client.patch(url, content=data[:150_000], headers={**chunk_h, "Upload-Offset": "0"}).status_code
        == 200
    )

    def interrupted():  # the connection drops after 70 000 more bytes
        yield data[150_000:200_000]
        yield data[200_000:220_000]
        raise ConnectionResetError("cable pulled")

    with pytest.raises(ConnectionResetError):
        client.patch(url, content=interrupted(), headers={**chunk_h, "Upload-Offset": "150000"})
    head = client.head(url, headers=h)
    offset = int(head.headers["Upload-Offset"])
    assert head.status_code == 200 and 150_000 <= offset <= 220_000
    stale = client.patch(url, content=data[:10], headers={**chunk_h, "Upload-Offset": "0"})
    assert stale.status_code == 409 and stale.headers["Upload-Offset"] == str(offset)
    r = client.patch(url, content=data[offset:], headers={**chunk_h, "Upload-Offset": str(offset)})
    assert r.status_code == 200 and r.json()["state"] == "complete"
    assert (settings.recordings_dir / f"{up['id']}.mcap").read_bytes() == data
    assert client.get(url, headers=h).json()["offset"] == len(data)


def test_upload_rejections(service, tmp_path):
    client, toks, _ = service
    h = auth(toks["run"])
    _, r = upload(client, toks["run"], b"not an mcap file at all" * 100, chunk=10_000, sha=False)
    assert r.status_code == 422 and "not a replaybench recording" in r.json()["detail"]
    data = make_recording(tmp_path / "r.mcap").read_bytes()
    up = client.post(
        f"{API}/recordings/uploads",
        json={"name": "x", "size_bytes": len(data), "sha256": "0" * 64},
        headers=h,
    ).json()
    chunk_h = {**h, "Content-Type": "application/offset+octet-stream", "Upload-Offset": "0"}
    r = client.patch(f"{API}/recordings/uploads/{up['id']}", content=data, headers=chunk_h)
    assert r.status_code == 422 and "sha256" in r.json()["detail"]
    up = client.post(f"{API}/recordings/uploads", json={"name": "x", "size_bytes": 10}, headers=h).json()
    url = f"{API}/recordings/uploads/{up['id']}"
    assert client.patch(url, content=b"x" * 11, headers=chunk_h).status_code == 422
    assert (
        client.patch(url, content=b"x", headers={**chunk_h, "Content-Type": "text/plain"}).status_code == 415
    )
    assert (
        client.patch(
            url, content=b"x", headers={**h, "Content-Type": "application/offset+octet-stream"}
        ).status_code
        == 422
    )  # no Upload-Offset
    assert client.delete(url, headers=h).status_code == 204
    assert client.head(url, headers=h).status_code == 404
    assert (
        client.post(f"{API}/recordings/uploads", json={"name": "x", "size_bytes": -1}, headers=h).status_code
        == 422
    )


def test_recording_as_campaign_source_and_baselines(service, tmp_path):
    client, toks, _ = service
    rec_id, _ = upload(client, toks["run"], make_recording(tmp_path / "r.mcap").read_bytes())
    body = campaign_body(name="rec")
    body["sources"] = [{"recording": rec_id}]
    cid = client.post(f"{API}/campaigns", json=body, headers=auth(toks["run"])).json()["id"]
    st = wait_campaign(client, toks["read"], cid)
    assert st["state"] == "done"
    run_a, run_b = (r["run_id"] for r in st["runs"])
    h = auth(toks["run"])
    r = client.post(f"{API}/baselines", json={"name": "clean-ref", "run_id": run_a, "note": "v1"}, headers=h)
    assert r.status_code == 201 and r.json()["metrics"]["hpe_p95_m"] == st["runs"][0]["metrics"]["hpe_p95_m"]
    assert (
        client.post(f"{API}/baselines", json={"name": "clean-ref", "run_id": run_a}, headers=h).status_code
        == 422
    )
    assert (
        client.post(f"{API}/baselines", json={"name": "nope", "run_id": "f" * 16}, headers=h).status_code
        == 404
    )
    hr = auth(toks["read"])
    assert [b["name"] for b in client.get(f"{API}/baselines", headers=hr).json()] == ["clean-ref"]
    assert client.get(f"{API}/baselines/clean-ref", headers=hr).json()["run_id"] == run_a
    cmp = client.get(f"{API}/baselines/clean-ref/compare/{run_b}", headers=hr).json()
    assert cmp["metrics"]["n_epochs"]["diff"] == 0
    assert client.delete(f"{API}/baselines/clean-ref", headers=h).status_code == 403
    assert client.delete(f"{API}/baselines/clean-ref", headers=auth(toks["admin"])).status_code == 204
    assert client.get(f"{API}/baselines/clean-ref", headers=hr).status_code == 404


def test_openapi_schema_is_published(service):
    client, _, _ = service
    schema = client.get("/openapi.json").json()
    assert (
        "/api/v1/campaigns" in schema["paths"] and "/api/v1/recordings/uploads/{upload_id}" in schema["paths"]
    )
