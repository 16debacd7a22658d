"""Service load bench (loopback only, bounded):

1. 20 concurrent clients (threads, each with its own keep-alive connection) poll
   ``GET /api/v1/campaigns/{id}`` while a campaign runs; prints the request count and the latency
   percentiles (p50/p95/p99/max) over every request. Two modes, each on a fresh campaign:
   back to back (``--interval-s 0``: a client sends its next request as soon as it has the
   answer) and realistic polling (``0.25``: 4 Hz per client).
2. A 1 GB recording is uploaded through the resumable protocol in 8 MB chunks while the
   server's RSS is sampled every 50 ms; prints the peak RSS.

The server is ``replaybench serve`` in a subprocess on 127.0.0.1 with a temporary storage root.
Until the pipeline lands, runs use the deterministic stand-in from tests/campaign (each run sleeps
``--run-s``), so the numbers measure the service, not the signal processing.

    .venv/bin/python bench/service_load.py [--clients 20] [--runs 12] [--run-s 2] [--upload-mb 1024]
        [--interval-s 0 0.25] [--no-access-log] [--database-url postgresql+psycopg://...]
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import httpx
import numpy as np

REPO = Path(__file__).resolve().parents[1]
REPLAYBENCH = Path(sys.executable).with_name("replaybench")
CHUNK = 8 * 2**20


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def start_server(
    root: Path, port: int, run_s: float, access_log: bool = True, database_url: str | None = None
) -> tuple[subprocess.Popen, str]:
    scenarios = root / "scenarios"
    scenarios.mkdir()
    (scenarios / "bench.yaml").write_text(f"title: bench stand-in\nfake_sleep_s: {run_s}\n")
    env = dict(
        os.environ,
        REPLAYBENCH_STORAGE=str(root / "storage"),
        REPLAYBENCH_PORT=str(port),
        REPLAYBENCH_HOST="127.0.0.1",
        REPLAYBENCH_EXECUTOR="local:2",
        REPLAYBENCH_RUN_FUNCTION="fakepipeline:run_spec",
        REPLAYBENCH_SCENARIOS_DIR=str(scenarios),
        PYTHONPATH=str(REPO / "tests" / "campaign"),
        REPLAYBENCH_MAX_UPLOAD_BYTES=str(4 * 2**30),
        REPLAYBENCH_ACCESS_LOG=str(access_log).lower(),
    )
    if database_url:
        env["REPLAYBENCH_DATABASE_URL"] = database_url
    token = subprocess.run(
        [str(REPLAYBENCH), "token", "create", "--scope", "admin"],
        env=env,
        check=True,
        capture_output=True,
        text=True,
    ).stdout.strip()
    log = open(root / "server.log", "wb")  # noqa: SIM115 - lives as long as the server
    proc = subprocess.Popen(
        [str(REPLAYBENCH), "serve"], env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True
    )
    for _ in range(300):
        try:
            if httpx.get(f"http://127.0.0.1:{port}/api/v1/health", timeout=1).status_code == 200:
                return proc, token
        except httpx.HTTPError:
            time.sleep(0.1)
    raise SystemExit("server did not start; see " + str(root / "server.log"))


def poll_load(base: str, token: str, clients: int, runs: int, interval_s: float = 0.0, seed: int = 0) -> None:
    h = {"Authorization": f"Bearer {token}"}
    receivers = ["scalar", "tc", "tc-ms", "utc", "utc-ms", "gnss-sdr"][: max(1, min(6, runs))]
    body = {
        "name": "load",
        "seed": seed,  # a new seed per mode: new run ids, so no run is reused from the previous mode
        "sources": [{"scenario": "bench"}],
        "receivers": receivers,
        "impairments": {"clean": []} if runs <= 6 else {"clean": [], "cw": [{"type": "cw", "jn_db": 20}]},
    }
    cid = httpx.post(f"{base}/campaigns", json=body, headers=h, timeout=10).json()["id"]
    latencies: list[list[float]] = [[] for _ in range(clients)]
    done = threading.Event()

    def client(k: int) -> None:
        with httpx.Client(headers=h, timeout=10) as c:
            while not done.is_set():
                t0 = time.perf_counter()
                r = c.get(f"{base}/campaigns/{cid}")
                latencies[k].append(time.perf_counter() - t0)
                if r.json()["state"] in ("done", "failed", "cancelled"):
                    done.set()
                if interval_s:
                    time.sleep(interval_s)

    threads = [threading.Thread(target=client, args=(k,)) for k in range(clients)]
    t0 = time.perf_counter()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    wall = time.perf_counter() - t0
    lat = np.concatenate([np.asarray(x) for x in latencies]) * 1e3
    p50, p95, p99 = np.percentile(lat, [50, 95, 99])
    n_runs = len(receivers) * len(body["impairments"])
    mode = "back to back" if not interval_s else f"every {interval_s:g} s"
    print(
        f"status polling ({mode}): {clients} clients, {lat.size} requests in {wall:.1f} s "
        f"while a {n_runs}-run campaign ran: p50 {p50:.1f} ms, p95 {p95:.1f} ms, p99 {p99:.1f} ms, "
        f"max {lat.max():.1f} ms"
    )


def write_recording(path: Path, size_mb: int) -> None:
    sys.path.insert(0, str(REPO))
    from replaybench.store.writer import RecordingWriter

    fs = 4.0e6  # ci8: 8 MB per second of IQ
    block = np.zeros(2 * int(fs), np.int8)
    with RecordingWriter(path, start_gps_ns=1_400_000_000 * 10**9, title="bench 1 GB") as w:
        w.add_band(
            "L1", sample_rate_hz=fs, center_freq_hz=1575.42e6, if_freq_hz=0.0, sample_format="ci8", bits=8
        )
        for _ in range(max(1, size_mb // 8)):
            w.write_iq("L1", block)


def upload_rss(base: str, token: str, pid: int, path: Path) -> None:
    h = {"Authorization": f"Bearer {token}"}
    size = path.stat().st_size
    up = httpx.post(
        f"{base}/recordings/uploads", json={"name": path.name, "size_bytes": size}, headers=h
    ).json()
    url = f"{base}/recordings/uploads/{up['id']}"
    peak, stop = [_rss_mb(pid)], threading.Event()
    start_rss = peak[0]

    def sample() -> None:
        while not stop.is_set():
            peak.append(_rss_mb(pid))
            time.sleep(0.05)

    sampler = threading.Thread(target=sample)
    sampler.start()
    t0 = time.perf_counter()
    with open(path, "rb") as f, httpx.Client(headers=h, timeout=120) as c:
        offset = 0
        while offset < size:
            chunk = f.read(CHUNK)
            r = c.patch(
                url,
                content=chunk,
                headers={"Upload-Offset": str(offset), "Content-Type": "application/offset+octet-stream"},
            )
            r.raise_for_status()
            offset = int(r.headers["Upload-Offset"])
    wall = time.perf_counter() - t0
    stop.set()
    sampler.join()
    state = r.json()["state"]
    print(
        f"upload: {size / 2**20:.0f} MiB in {wall:.1f} s ({size / 2**20 / wall:.0f} MiB/s), state {state}; "
        f"server RSS {start_rss:.0f} MB before, peak {max(peak):.0f} MB"
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clients", type=int, default=20)
    ap.add_argument("--runs", type=int, default=12)
    ap.add_argument("--run-s", type=float, default=2.0)
    ap.add_argument("--upload-mb", type=int, default=1024)
    ap.add_argument(
        "--interval-s",
        type=float,
        nargs="+",
        default=[0.0, 0.25],
        help="pause between a client's polls; one load phase per value",
    )
    ap.add_argument("--no-access-log", action="store_true", help="serve without per-request log lines")
    ap.add_argument("--database-url", help="an empty database for the server (default: SQLite in the root)")
    args = ap.parse_args()
    root = Path(tempfile.mkdtemp(prefix="rb-service-bench-"))
    port = _port()
    proc, token = start_server(root, port, args.run_s, not args.no_access_log, args.database_url)
    base = f"http://127.0.0.1:{port}/api/v1"
    try:
        for k, interval_s in enumerate(args.interval_s):
            poll_load(base, token, args.clients, args.runs, interval_s, seed=k + 1)
        rec = root / "big.mcap"
        write_recording(rec, args.upload_mb)
        upload_rss(base, token, proc.pid, rec)
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=30)
        shutil.rmtree(root, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
