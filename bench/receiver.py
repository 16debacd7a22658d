"""replaybench scalar receiver vs GNSS-SDR on the same synthesized 60 s, 4 Msps ci8 static recording,
and the throughput of the ultra-tight ``utc-ms`` mode (vector tracking) on it.

    .venv/bin/python bench/receiver.py [--duration 60] [--workdir bench-out/receiver] [--start cold]
                                       [--threads 1,2]

Steps: synthesize (or reuse) the recording, export it as a flat ci8 file with a GNSS-SDR
configuration (8 channels), run both receivers, and print wall time, CPU time (user + sys of the
child process), signal-seconds per wall-second, TTFF and HPE percentiles (numpy "linear") against
the scenario truth. replaybench runs once per ``--threads`` value (tracking threads of the one
process; GNSS-SDR runs its own threads). Nothing is hard-coded: every figure printed is measured
by this run; on a shared machine the CPU-time ratio is the figure the other load disturbs least.

The recording carries the scenario's IMU, odometer and camera logs (the sensors do not change the
IQ), so ``utc-ms`` runs on the same file with 1 tracking thread; its signal-seconds per wall- and
per CPU-second are printed with the ratio to the 1-thread scalar run (target ≥ 0.5)."""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import resource
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
PY = sys.executable

SCENARIO = """\
name: bench-static
seed: 3
duration_s: {duration}
start_gps: 2022-01-01T12:00:00
nav: {nav}
frontend: {{sample_rate_hz: 4.0e6, if_freq_hz: 0.0, bandwidth_hz: 2.5e6, sample_format: ci8}}
trajectory: {{type: static, position: [45.0625, 7.6622, 250.0]}}
environment: {{type: open-sky}}
signals: {{cn0_dbhz: 45, iono: true, tropo: true, elevation_mask_deg: 5}}
clock: {{bias_s: 1.0e-4, drift_ppm: 0.05}}
sensors: {{imu: {{grade: consumer-mems}}, odometer: {{}}, visual: {{}}}}
"""
# utc-ms on the static recording: the heading is known (the navigator starts at its first fix
# instead of waiting for motion), so vector tracking engages right after it
UTC_MS_CONFIG = "fusion: {initial_heading_deg: 0.0}\n"


def _timed(cmd: list[str], cwd: Path | None = None, log: Path | None = None) -> tuple[float, float, int]:
    """(wall s, child CPU s, return code) of one command."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    with open(log, "w") if log else open(os.devnull, "w") as fh:
        rc = subprocess.run(cmd, cwd=cwd, stdout=fh, stderr=subprocess.STDOUT, check=False).returncode
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, rc


def _truth(rec_path: Path) -> np.ndarray:
    sys.path.insert(0, str(REPO))
    from replaybench.store import open_recording

    with open_recording(rec_path) as rec:
        ref = rec.read_sensor("/reference")
    return np.array([ref["x_m"][0], ref["y_m"][0], ref["z_m"][0]])


def _start_gps_s(rec_path: Path) -> float:
    from replaybench.store import open_recording

    with open_recording(rec_path) as rec:
        return rec.start_gps_ns * 1e-9


def _hpe_from_llh(lat, lon, h, truth) -> np.ndarray:
    from replaybench.core.frames import ecef_to_enu, geodetic_to_ecef

    if len(lat) == 0:
        return np.zeros(0)
    enu = ecef_to_enu(geodetic_to_ecef(np.asarray(lat), np.asarray(lon), np.asarray(h)), truth)
    return np.hypot(enu[..., 0], enu[..., 1])


def _nmea_positions(path: Path):
    """(lat, lon, h) of valid GGA sentences."""
    lat, lon, h = [], [], []
    if not path.exists():
        return lat, lon, h
    for line in path.read_text(errors="replace").splitlines():
        f = line.split(",")
        if not re.match(r"\$G.GGA", f[0]) or len(f) < 10 or f[6] in ("", "0") or not f[2]:
            continue
        la = int(f[2][:2]) + float(f[2][2:]) / 60.0
        lo = int(f[4][:3]) + float(f[4][3:]) / 60.0
        lat.append(-la if f[3] == "S" else la)
        lon.append(-lo if f[5] == "W" else lo)
        h.append(float(f[9]) + (float(f[11]) if f[11] else 0.0))
    return lat, lon, h


def _stats(hpe: np.ndarray) -> str:
    if hpe.size == 0:
        return "no fix"
    p = np.percentile(hpe, [50, 75, 95])
    return (
        f"HPE50 {p[0]:.2f} m  HPE75 {p[1]:.2f} m  HPE95 {p[2]:.2f} m  max {hpe.max():.2f} m  "
        f"({hpe.size} fixes)"
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--workdir", type=Path, default=REPO / "bench-out" / "receiver")
    ap.add_argument("--start", choices=("cold", "warm", "hot"), default="cold")
    ap.add_argument("--skip-gnss-sdr", action="store_true")
    ap.add_argument(
        "--threads",
        default="1,2",
        help="comma-separated replaybench tracking thread counts to run (GNSS-SDR uses several threads)",
    )
    args = ap.parse_args()
    wd = args.workdir.resolve()
    wd.mkdir(parents=True, exist_ok=True)
    exe_rb = Path(PY).parent / "replaybench"
    rb = (
        [str(exe_rb)]
        if exe_rb.exists()
        else [PY, "-c", "import sys; from replaybench.cli import main; sys.exit(main(sys.argv[1:]))"]
    )
    rec = wd / f"static_{args.duration:g}s_sensors.mcap"
    if not rec.exists():
        sc = wd / "scenario.yaml"
        sc.write_text(
            SCENARIO.format(duration=args.duration, nav=REPO / "scenarios" / "data" / "brdc0010.22n")
        )
        wall, _, rc = _timed(rb + ["synth", str(sc), "--out", str(rec), "--no-progress"], cwd=REPO)
        if rc:
            print("synth failed", file=sys.stderr)
            return 1
        print(f"synthesized {rec.name} in {wall:.1f} s")
    truth = _truth(rec)

    # --- replaybench (first a 1 s run so numba's on-disk cache is warm, as it is in normal use)
    _timed(
        rb + ["receive", str(rec), "--out", str(wd / "warmup.mcap"), "--duration", "1", "--no-progress"],
        cwd=REPO,
    )
    rb_runs = []
    for threads in [int(t) for t in str(args.threads).split(",") if t.strip()]:
        nmea = wd / f"replaybench_t{threads}.nmea"
        log = wd / f"replaybench_t{threads}.log"
        wall_rb, cpu_rb, rc = _timed(
            rb
            + [
                "receive",
                str(rec),
                "--out",
                str(wd / f"replaybench_t{threads}.mcap"),
                f"--{args.start}",
                "--nmea",
                str(nmea),
                "--json",
                "--no-progress",
                "--threads",
                str(threads),
            ],
            cwd=REPO,
            log=log,
        )
        summary = json.loads(log.read_text().strip().splitlines()[-1]) if rc == 0 else {}
        hpe_rb = _hpe_from_llh(*_nmea_positions(nmea), truth)
        print(
            f"replaybench ({args.start} start, 8 channels, {threads} thread(s)): "
            f"wall {wall_rb:.1f} s, CPU {cpu_rb:.1f} s, "
            f"{args.duration / wall_rb:.2f}x real time ({args.duration / max(cpu_rb, 1e-9):.2f}x per CPU s), "
            f"TTFF {summary.get('ttff_s')} s; {_stats(hpe_rb)}" + ("" if rc == 0 else f"; FAILED rc {rc}")
        )
        rb_runs.append((threads, wall_rb, cpu_rb))

    # --- utc-ms (vector tracking + INS + odometer + visual) on the same recording, 1 thread
    rx_cfg = wd / "utc_ms.yaml"
    rx_cfg.write_text(UTC_MS_CONFIG)
    log = wd / "utc_ms.log"
    wall_u, cpu_u, rc = _timed(
        rb + ["receive", str(rec), "--mode", "utc-ms", "--out", str(wd / "utc_ms.mcap"), f"--{args.start}",
              "--config", str(rx_cfg), "--nmea", str(wd / "utc_ms.nmea"), "--json", "--no-progress",
              "--threads", "1"],
        cwd=REPO, log=log,
    )
    summary = json.loads(log.read_text().strip().splitlines()[-1]) if rc == 0 else {}
    engaged = summary.get("vector_engaged_t_gps_s")
    t0_rec = _start_gps_s(rec)
    print(
        f"replaybench utc-ms ({args.start} start, 1 thread): wall {wall_u:.1f} s, CPU {cpu_u:.1f} s, "
        f"{args.duration / wall_u:.2f}x real time ({args.duration / max(cpu_u, 1e-9):.2f}x per CPU s), "
        f"vector tracking from t = {engaged - t0_rec if engaged else float('nan'):.1f} s on "
        f"{len(summary.get('vector_channels', []))} channels, {summary.get('vector_steps')} steps; "
        f"{_stats(_hpe_from_llh(*_nmea_positions(wd / 'utc_ms.nmea'), truth))}"
        + ("" if rc == 0 else f"; FAILED rc {rc}")
    )
    one = next(((w, c) for t, w, c in rb_runs if t == 1), None)
    if one is not None and rc == 0:
        print(
            f"throughput ratio utc-ms / scalar (1 thread): wall {one[0] / wall_u:.2f}, "
            f"CPU {one[1] / max(cpu_u, 1e-9):.2f} (target >= 0.5)"
        )

    # --- GNSS-SDR
    exe = shutil.which("gnss-sdr")
    if args.skip_gnss_sdr or exe is None:
        print("GNSS-SDR: skipped" + ("" if exe else " (gnss-sdr not installed)"))
        return 0
    flat = wd / "static.ci8"
    conf = wd / "static.conf"
    if not flat.exists() or not conf.exists():
        rc = _timed(rb + ["export-iq", str(rec), "--out", str(flat), "--gnss-sdr-conf", "-q"], cwd=REPO)[2]
        produced = sorted(wd.glob("static*.conf"))
        if rc or not produced:
            print("export-iq failed", file=sys.stderr)
            return 1
        conf = produced[0]
    gs_nmea = wd / "static.nmea"
    gs_nmea.unlink(missing_ok=True)
    wall_gs, cpu_gs, rc = _timed([exe, f"--config_file={conf}"], cwd=wd, log=wd / "gnss-sdr.log")
    hpe_gs = _hpe_from_llh(*_nmea_positions(gs_nmea), truth)
    print(
        f"GNSS-SDR (8 channels, ibyte): wall {wall_gs:.1f} s, CPU {cpu_gs:.1f} s, "
        f"{args.duration / wall_gs:.2f}x real time ({args.duration / max(cpu_gs, 1e-9):.2f}x per CPU s), "
        f"rc {rc}; {_stats(hpe_gs)}"
    )
    for threads, wall_rb, cpu_rb in rb_runs:
        ratio = wall_gs / wall_rb if wall_rb > 0 else math.nan
        print(
            f"speed ratio GNSS-SDR / replaybench ({threads} thread(s)): wall {ratio:.2f}, "
            f"CPU {cpu_gs / max(cpu_rb, 1e-9):.2f}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
