"""Jamming ladder on the open-sky kart: availability and HPE95 of every receiver mode under light,
medium and strong wideband jamming, beside the thesis' pattern (../shared/REFERENCE.md).

Usage: .venv/bin/python bench/jamming_ladder.py [--levels light,medium,strong]
       [--modes scalar,tc,tc-ms,utc,utc-ms] [--out DIR] [--json]

The cells are those of the campaign scenarios/campaigns/jamming-ladder.yaml (one scenario and seed,
the impairment sets light / medium / strong, the five receivers, the jammed scoring window). The
clean recording is synthesized once, impaired once per level, and each cell is replayed from it
with ``replaybench.pipeline`` (the same stages as ``replaybench run`` / ``campaign``).

The C/N0 drop of a level is measured from the receiver's own
/rx/channels log of the ``utc-ms`` run (vector channels keep reporting through the jammer; the
scalar loops lose lock at the strong level): per satellite, median C/N0 over the jammed window
minus the median over 5 s … jammer start, then the median over satellites. Every number printed
is measured by this run; the thesis column is quoted from REFERENCE.md."""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from replaybench.pipeline.results import read_result_channels
from replaybench.pipeline.run import run_spec
from replaybench.pipeline.spec import RunSpec
from replaybench.pipeline.stages import impair_stage, synth_stage

REPO = Path(__file__).resolve().parents[1]
CAMPAIGN = REPO / "scenarios" / "campaigns" / "jamming-ladder.yaml"
CN0_MODE = "utc-ms"  # whose /rx/channels C/N0 log measures the drop
PRE_JAM_FROM_S = 5.0  # C/N0 reference interval starts here (channels settled) [s after start]
THESIS = {  # REFERENCE.md "What the thesis measured": availability (HPE95) per level
    ("scalar", "medium"): "0 %", ("scalar", "strong"): "0 %",
    ("tc", "medium"): "0 %", ("tc", "strong"): "0 %",
    ("utc", "medium"): "100 %", ("utc", "strong"): "0 %",
    ("utc-ms", "strong"): "100 % (17 m)",
}


def planned_cells(levels=None, modes=None) -> list:
    """The campaign's planned runs (``PlannedRun``), optionally restricted to levels / modes."""
    from replaybench.campaign.planner import plan_campaign
    from replaybench.campaign.spec import load_campaign

    cells = plan_campaign(load_campaign(CAMPAIGN), CAMPAIGN.parent, [REPO / "scenarios"])
    return [
        c for c in cells
        if (levels is None or c.axes["impairments"] in levels)
        and (modes is None or c.axes["receiver"] in modes)
    ]


def _say(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def jammer(spec: RunSpec) -> dict:
    return next(s for s in spec.impairments if s.get("type") in ("wideband", "chirp"))


def synthesize_clean(spec: RunSpec, out: Path) -> Path:
    """The clean recording every level is derived from (impairments of ``spec`` ignored)."""
    clean = spec.model_copy(update={"impairments": [], "name": "ladder-clean"})
    t = time.perf_counter()
    synth_stage(clean, out, lambda f: None)
    _say(f"synthesized {out.name} ({spec.duration_s:g} s) in {time.perf_counter() - t:.0f} s")
    return out


def cn0_drop_db(result_mcap: Path, t0_gps_s: float, jam_start_s: float, window_s) -> float:
    """Median over satellites of (median C/N0 jammed − median C/N0 before the jammer) [dB]."""
    ch = read_result_channels(result_mcap)
    t = ch["t_gps_s"] - t0_gps_s
    drops = []
    for prn in np.unique(ch["prn"]):
        m = (ch["prn"] == prn) & np.isfinite(ch["cn0_dbhz"])
        before = ch["cn0_dbhz"][m & (t >= PRE_JAM_FROM_S) & (t < jam_start_s)]
        during = ch["cn0_dbhz"][m & (t >= window_s[0]) & (t < window_s[1])]
        if before.size >= 5 and during.size >= 5:
            drops.append(float(np.median(during) - np.median(before)))
    return float(np.median(drops)) if drops else float("nan")


def run_level(level: str, cells: list, clean: Path, work: Path) -> list[dict]:
    """Impair ``clean`` with the level's steps and replay every cell of the level from it."""
    spec0 = cells[0].spec
    rec = work / f"{level}.mcap"
    t = time.perf_counter()
    impair_stage(clean, rec, spec0.impairments, spec0.seed, lambda f: None)
    jam = jammer(spec0)
    _say(f"[{level}] impaired ({jam['type']}, J/N {jam['jn_db']} dB) in {time.perf_counter() - t:.0f} s")
    rows = []
    for cell in cells:
        mode = cell.axes["receiver"]
        t = time.perf_counter()
        run = cell.spec.model_copy(update={"scenario": None, "recording": str(rec), "impairments": [],
                                           "base_dir": None})
        res = run_spec(run, work / level / mode)
        payload = json.loads((res.run_dir / "metrics.json").read_text())
        m = res.metrics
        rows.append({
            "level": level, "mode": mode, "jn_db": jam["jn_db"],
            "availability_pct": m["availability_pct"], "hpe_p95_m": m["hpe_p95_m"],
            "n_valid": m["n_valid"], "n_expected": m["n_expected"],
            "result_mcap": res.files["result_mcap"], "t0_gps_s": payload["t0_gps_s"],
        })
        _say(f"[{level}] {mode:7s} availability {m['availability_pct']:5.1f} %  HPE95 "
             f"{_fmt_m(m['hpe_p95_m'])}  ({time.perf_counter() - t:.0f} s)")
    jam_start = float(jam.get("start_s", 0.0))
    window = spec0.score["window_s"]
    src = next((r for r in rows if r["mode"] == CN0_MODE), rows[0])
    drop = cn0_drop_db(src["result_mcap"], src["t0_gps_s"], jam_start, window)
    _say(f"[{level}] measured C/N0 drop {drop:.1f} dB ({src['mode']} channel log)")
    for r in rows:
        r["cn0_drop_db"] = drop
        r["cn0_from_mode"] = src["mode"]
        r["result_mcap"] = str(r["result_mcap"])
    return rows


def _fmt_m(x) -> str:
    return "   –   " if x is None else f"{x:6.2f} m"


def print_table(rows: list[dict]) -> None:
    print("| level | J/N | C/N0 drop (measured) | mode | availability | HPE95 | thesis |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['level']} | {r['jn_db']:g} dB | {r['cn0_drop_db']:.1f} dB ({r['cn0_from_mode']}) | "
            f"{r['mode']} | {r['availability_pct']:.1f} % ({r['n_valid']}/{r['n_expected']}) | "
            f"{_fmt_m(r['hpe_p95_m']).strip()} | {THESIS.get((r['mode'], r['level']), '–')} |"
        )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--levels", default=None, help="comma-separated impairment sets (default: all)")
    ap.add_argument("--modes", default=None, help="comma-separated receivers (default: all)")
    ap.add_argument("--out", type=Path, default=None, help="keep the runs here (default: a temp dir)")
    ap.add_argument("--json", action="store_true", help="print the rows as JSON instead of the table")
    args = ap.parse_args(argv)
    levels = args.levels.split(",") if args.levels else None
    modes = args.modes.split(",") if args.modes else None
    cells = planned_cells(levels, modes)
    if not cells:
        ap.error(f"no campaign cell matches levels {levels} and modes {modes}")
    order = list(dict.fromkeys(c.axes["impairments"] for c in cells))
    t_all = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="ladder-") as tmp:
        work = args.out or Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        clean = synthesize_clean(cells[0].spec, work / "clean.mcap")
        rows = []
        for k, level in enumerate(order, 1):
            _say(f"== level {k}/{len(order)}: {level}")
            rows += run_level(level, [c for c in cells if c.axes["impairments"] == level], clean, work)
    _say(f"ladder done in {time.perf_counter() - t_all:.0f} s")
    if args.json:
        print(json.dumps(rows, indent=2))
    else:
        print_table(rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
