"""The steps of ``replaybench demo``. Every step runs the real command on data shipped inside
the package (``replaybench/data``), so a fresh clone needs no download and no ../shared."""

from __future__ import annotations

import filecmp
import shutil
import time
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import click

from replaybench.core.errors import ReplaybenchError

__all__ = ["run_demo", "DEMO_CAPTURE"]

DEMO_CAPTURE = "pocketsdr_L1_20211202_084700_4MHz_IQ_100ms.bin"


def _step(title: str) -> None:
    click.secho(f"\n== {title}", bold=True)


def _run(args: list[str]) -> None:
    from replaybench.cli import main

    click.echo("$ replaybench " + " ".join(args))
    rc = main(args)
    if rc != 0:
        raise ReplaybenchError(f"demo step `replaybench {' '.join(args)}` failed with exit code {rc}")


def _data_file(name: str) -> Path:
    return Path(str(resources.files("replaybench") / "data" / name))


def demo_store(out: Path) -> None:
    """Import a real sky capture (PocketSDR, MAX2771, I − jQ), inspect it, export it back."""
    capture = _data_file(DEMO_CAPTURE)
    rec = out / "pocketsdr.mcap"
    _step("Import a real GPS L1 capture (PocketSDR, 4 Msps int8 I/Q, Q inverted) into a recording")
    _run(
        [
            "import-iq",
            str(capture),
            "--format",
            "ci8",
            "--fs",
            "4e6",
            "--center-freq",
            "1575.42e6",
            "--if-freq",
            "0",
            "--iq-conjugate",
            "--start-gps",
            "2021-12-02T08:47:18",
            "--static-position",
            "35.68,139.77,40",
            "--title",
            "PocketSDR Tokyo 2021-12-02",
            "--out",
            str(rec),
            "--quiet",
        ]
    )
    _step("Inspect it")
    _run(["inspect", str(rec)])
    _step("Export it back to a flat file with SigMF metadata and a GNSS-SDR configuration")
    flat = out / "pocketsdr_export.bin"
    _run(["export-iq", str(rec), "--out", str(flat), "--sigmf", "--gnss-sdr-conf", "--quiet"])
    same = filecmp.cmp(capture, flat, shallow=False)
    click.echo(f"round trip byte-identical to the original capture: {'yes' if same else 'NO'}")
    if not same:
        raise ReplaybenchError("demo: exported IQ differs from the imported capture")


SCENARIO_DIR = Path(__file__).resolve().parents[2] / "scenarios"
JAM_START_S = 30.0
JAMMING = [{"type": "wideband", "jn_db": 20.0, "bandwidth_hz": 2.0e6, "start_s": JAM_START_S}]
KART_ALIGNED_S = 15.0


@dataclass(frozen=True)
class DemoRun:
    label: str
    scenario: str  # file in scenarios/
    duration_s: float
    modes: tuple[str, ...]
    impairments: tuple = ()
    start: str = "hot"
    cn0_mask_dbhz: float | None = None  # the scalar WLS mask (None: the receiver's default)
    score_from_s: float | None = None  # start of the scored window (None: the whole run)


DEMO_RUNS = (
    DemoRun("static clean", "demo-static.yaml", 60.0, ("scalar",), start="cold"),
    # the kart runs use the jamming ladder's receivers (scenarios/campaigns/jamming-ladder.yaml): WLS
    # mask at the 35 dB-Hz vector exclusion level, the jammer its "strong" level
    # the clean kart is scored once the fusion filters run (10-s rest for the alignment, heading when
    # it moves at ~14 s), as in scenarios/campaigns/fusion-must-show.yaml
    DemoRun("kart clean", "open-sky-kart.yaml", 60.0, ("scalar", "tc", "utc-ms"), cn0_mask_dbhz=35.0,
            score_from_s=KART_ALIGNED_S),
    DemoRun("kart jammed", "open-sky-kart.yaml", 60.0, ("scalar", "tc", "utc-ms"), tuple(JAMMING),
            cn0_mask_dbhz=35.0),
    DemoRun("urban clean", "urban-drive.yaml", 60.0, ("scalar", "tc-ms", "utc-ms")),
)


def demo_runs(out: Path, runs=DEMO_RUNS) -> list[tuple[str, str, dict, Path]]:
    """Synthesize, impair, replay and score each demo run in every available receiver mode."""
    from replaybench.pipeline.run import load_run_file, run_spec
    from replaybench.receiver.registry import available_modes

    have = set(available_modes())
    results = []
    for run in runs:
        base = load_run_file(SCENARIO_DIR / run.scenario)
        pvt = {} if run.cn0_mask_dbhz is None else {"pvt": {"cn0_mask_dbhz": run.cn0_mask_dbhz}}
        for mode in (m for m in run.modes if m in have):
            spec = base.model_copy(
                update={
                    "duration_s": run.duration_s,
                    "impairments": list(run.impairments),
                    "receiver": {"mode": mode, "start": run.start, **pvt},
                    "name": f"{base.name}-{mode}",
                    "score": _score(run),
                }
            )
            _step(f"{run.label}: {run.scenario} ({run.duration_s:g} s) through {mode}")
            d = out / "runs" / f"{run.label.replace(' ', '-')}-{mode}"
            t = time.perf_counter()
            res = run_spec(spec, d, keep_recording=False)
            m = res.metrics
            click.echo(
                f"HPE50 {_f(m['hpe_p50_m'])} m, HPE95 {_f(m['hpe_p95_m'])} m, availability "
                f"{_f(m['availability_pct'])} %, TTFF {_f(m['ttff_s'])} s  ({time.perf_counter() - t:.0f} s)"
            )
            results.append((run.label, mode, m, res.files["report_html"]))
    return results


def _score(run: DemoRun) -> dict:
    if run.impairments:
        return {"window_s": [JAM_START_S, run.duration_s]}
    if run.score_from_s is not None:
        return {"window_s": [run.score_from_s, run.duration_s]}
    return {}


def _f(v) -> str:
    return "–" if v is None else f"{v:.2f}"


def print_table(results) -> None:
    click.secho("\n== Results", bold=True)
    click.echo(
        f"{'run':<14} {'mode':<8} {'HPE50 m':>8} {'HPE95 m':>8} {'avail %':>8} {'after 1st':>9} "
        f"{'TTFF s':>7} {'class':>5}"
    )
    for label, mode, m, _ in results:
        cls = "–" if m["service_class"] is None else str(m["service_class"])
        click.echo(
            f"{label:<14} {mode:<8} {_f(m['hpe_p50_m']):>8} {_f(m['hpe_p95_m']):>8} "
            f"{_f(m['availability_pct']):>8} {_f(m['availability_after_first_fix_pct']):>9} "
            f"{_f(m['ttff_s']):>7} {cls:>5}"
        )
    click.echo(
        f"(hot starts except the static run; jammed runs: wideband J/N 20 dB from {JAM_START_S:g} s, "
        f"scored over the jammed interval; kart clean scored from {KART_ALIGNED_S:g} s, after the fusion "
        "filters' alignment; 'after 1st' = availability from the first fix on, %)"
    )


def _hpe_series(run_dir: Path):
    import numpy as np

    path = run_dir / "epochs.csv"
    if not path.exists():
        return np.zeros(0), np.zeros(0)
    data = np.genfromtxt(path, delimiter=",", names=True)
    data = np.atleast_1d(data)
    return np.asarray(data["t_gps_s"], float), np.asarray(data["hpe_m"], float)


def write_summary_report(out: Path, results) -> Path:
    """One HTML page: every run's metrics side by side, an HPE CDF overlay per scenario."""
    from replaybench.pipeline.report import code_version, write_report
    from replaybench.scoring.plots import plot_hpe_cdf

    groups: dict[str, dict] = {}
    for label, mode, _, report in results:
        groups.setdefault(label, {})[mode] = _hpe_series(Path(report).parent)[1]
    plots = [
        (
            f"HPE CDF — {label}",
            plot_hpe_cdf(
                runs, out / "summary" / f"cdf-{label.replace(' ', '-')}.svg", title=f"HPE CDF — {label}"
            ),
        )
        for label, runs in groups.items()
    ]
    table = {f"{label} / {mode}": m for label, mode, m, _ in results}
    links = "\n".join(f"{label} / {mode}: {report}" for label, mode, _, report in results)
    return write_report(
        out / "summary.html",
        "replaybench demo — all runs",
        table,
        plots,
        {"per-run reports": links},
        {"code_version": code_version()},
    )


def run_demo(out_dir: str) -> None:
    """Run every demo step into ``out_dir`` (recreated)."""
    out = Path(out_dir)
    if out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True)
    t0 = time.perf_counter()
    demo_store(out)
    results = demo_runs(out)
    print_table(results)
    summary = write_summary_report(out, results)
    click.echo(f"\nper-run reports under {out / 'runs'}/*/report.html")
    click.echo(f"summary report (all runs, HPE CDF overlays): {summary}")
    click.secho(f"\ndemo finished in {time.perf_counter() - t0:.1f} s; outputs in {out}/", bold=True)
